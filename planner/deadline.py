"""The time limit of a run in every phase: Algorithm 1's "while not timed out", and the time
limit of the classical planner, hold while the input is parsed, grounded and turned into the
relaxed task of the heuristic, not only between search steps.

A phase that may run long takes a ``should_stop`` callback (``StopCheck``: the deadline or a
cancel flag, ``time_limit_check``) and polls it through a ``Poll`` every few iterations of its
inner loops, so that a huge input (a PDDL text of megabytes, a domain whose grounding explodes,
a goal of thousands of facts) ends within a fraction of a second of the limit.  A poll that
finds the time up raises ``Interrupted``; the run's entry point turns it into its "deadline" /
"time-limit" status, naming the phase.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

StopCheck = Callable[[], bool]
"""True once the run must stop (its deadline passed or it was cancelled)."""


class Interrupted(Exception):
    """A long computation (parsing, grounding, building LAZY's search space or a relaxed task,
    one node expansion) stopped because its ``should_stop`` callback returned True."""


def time_limit_check(
    time_limit: float | None,
    start: float | None = None,
    cancel: threading.Event | None = None,
) -> StopCheck | None:
    """``should_stop`` for ``time_limit`` seconds from ``start`` (a ``time.perf_counter()``
    value; default now) or until ``cancel`` is set; None when there is neither."""
    if time_limit is None and cancel is None:
        return None
    deadline = None if time_limit is None else (time.perf_counter() if start is None else start)
    if deadline is not None and time_limit is not None:
        deadline += time_limit
    clock = time.perf_counter

    def should_stop() -> bool:
        return (cancel is not None and cancel.is_set()) or (
            deadline is not None and clock() >= deadline
        )

    return should_stop


class Poll:
    """``poll()``: every ``every``-th call asks ``should_stop`` and raises ``Interrupted`` when it
    says so; cheap enough for an inner loop.  With ``should_stop`` None it never raises."""

    __slots__ = ("should_stop", "every", "left")

    def __init__(self, should_stop: StopCheck | None, every: int = 256) -> None:
        self.should_stop = should_stop
        self.every = every
        self.left = every

    def __call__(self) -> None:
        self.left -= 1
        if self.left <= 0:
            self.left = self.every
            if self.should_stop is not None and self.should_stop():
                raise Interrupted

    def now(self) -> None:
        """Ask ``should_stop`` at once (between the steps of a phase)."""
        if self.should_stop is not None and self.should_stop():
            raise Interrupted
