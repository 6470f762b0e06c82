"""Executors: where an evaluation's runs are done.

An ``Executor`` takes the pending ``RunTask``s and yields each one's ``RunRow`` as it
finishes (in any order); ``EXECUTORS`` registers them by name (``lazytamp evaluate --executor
NAME``), each a factory of ``workers`` (how many runs at a time).  ``local`` does every run in
its own process on this machine: a pybullet world (one client per process) is never shared,
and a run's memory goes with its process.  The processes come from a ``forkserver`` that
imported the planner, the evaluation's domains and (when a configuration needs it) torch
once, so a run starts in milliseconds; torch is held to one thread per run.  A run still
going ``grace`` seconds past its time limit (a stream evaluation that does not return) is
killed and recorded as ``killed``; a process that dies without a result as ``crashed``.
``ray`` sends each run to a Ray cluster as a task (``lazytamp.server.evaluation.ray_executor``);
``server`` queues each run on a running lazytamp server over its REST API
(``lazytamp.server.evaluation.server_executor``).
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol

from lazytamp.planner.registry import Registry
from lazytamp.server.evaluation.runs import RunRow, RunTask, execute, failed_row


class Executor(Protocol):
    """Does runs; yields each one's row as it finishes.  Made by its factory in ``EXECUTORS``
    with ``workers`` (runs at a time) and ``preload`` (modules a run needs, to import once)."""

    def run(self, tasks: Sequence[RunTask]) -> Iterator[RunRow]: ...


ExecutorFactory = Callable[..., Executor]
EXECUTORS: Registry[ExecutorFactory] = Registry("executor")


def _child(task: RunTask, conn: Connection) -> None:
    """A run's process: one run, its row sent back, then exit.  Ctrl-C is the evaluation's to
    handle (it stops the runs and keeps the rows so far), so the run ignores it."""
    import signal
    import sys

    from lazytamp.server.worker import _die_with_parent

    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ["OMP_NUM_THREADS"] = "1"  # for a torch this run imports itself
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    row = execute(task)
    conn.send(row)
    conn.close()


def _grace(time_limit: float) -> float:
    """How long past its limit a run may go before it is killed (the replay of a solved plan
    and the process's start-up come after or before the planner's clock)."""
    return 60.0 + 0.5 * time_limit


class LocalExecutor:
    """Runs on this machine, ``workers`` processes at a time, one process per run."""

    def __init__(
        self, workers: int = 2, preload: Sequence[str] = (), grace: float | None = None
    ) -> None:
        """``grace``: seconds a run may go past its limit (None: ``_grace`` of the limit)."""
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self.grace = grace
        self.context: Any = multiprocessing.get_context("forkserver")
        # takes effect when this interpreter's forkserver starts (the first run)
        self.context.set_forkserver_preload(
            ["lazytamp.server.evaluation.executor", "lazytamp.domains.solve", *preload]
        )

    def run(self, tasks: Sequence[RunTask]) -> Iterator[RunRow]:
        queue = list(reversed(tasks))
        live: dict[Connection, tuple[RunTask, Any, float]] = {}  # pipe -> task, process, start
        try:
            while queue or live:
                while queue and len(live) < self.workers:
                    task = queue.pop()
                    receiver, sender = self.context.Pipe(duplex=False)
                    process = self.context.Process(
                        target=_child,
                        args=(task, sender),
                        name=f"evaluate-run {task.problem} {task.config} {task.seed}",
                        daemon=True,
                    )
                    process.start()
                    sender.close()
                    live[receiver] = (task, process, time.monotonic())
                ready = wait(list(live), timeout=1.0)
                for conn in ready:
                    assert isinstance(conn, Connection)
                    task, process, started = live.pop(conn)
                    yield self._collect(conn, task, process, started)
                yield from self._kill_overdue(live)
        finally:
            for conn, (_, process, _) in live.items():
                process.kill()
                process.join(5)
                conn.close()

    @staticmethod
    def _collect(conn: Connection, task: RunTask, process: Any, started: float) -> RunRow:
        try:
            row: RunRow = conn.recv()
        except (EOFError, OSError):
            process.join(5)
            code = process.exitcode
            row = failed_row(
                task,
                "crashed",
                f"the run's process died (exit code {code})",
                time.monotonic() - started,
            )
        finally:
            conn.close()
        process.join(30)
        return row

    def _kill_overdue(self, live: dict[Connection, tuple[RunTask, Any, float]]) -> Iterator[RunRow]:
        now = time.monotonic()
        for conn, (task, process, started) in list(live.items()):
            grace = _grace(task.time_limit) if self.grace is None else self.grace
            if now - started > task.time_limit + grace:
                process.kill()
                process.join(5)
                conn.close()
                del live[conn]
                yield failed_row(
                    task,
                    "killed",
                    f"still running {now - started:.0f} s after it started (time limit"
                    f" {task.time_limit:g} s): killed",
                    now - started,
                )


EXECUTORS.add("local", LocalExecutor)
# each run a Ray task on a cluster (the optional ``ray`` extra; imported when chosen)
EXECUTORS.add_path("ray", "lazytamp.server.evaluation.ray_executor:RayExecutor")
# each run queued on a lazytamp server (its store, page and workers)
EXECUTORS.add_path("server", "lazytamp.server.evaluation.server_executor:ServerExecutor")
