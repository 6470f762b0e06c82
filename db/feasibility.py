"""Φ backed by SQLite: the feasibility database of the paper's Section "Incorporating Feedback".

Φ counts, per CG key of a stream instance (planner/cg.py), how often it was attempted and how
often it succeeded; φ(a|s) = min over a's streams of (N_success + 1) / (N_attempts + 1)
(planner/feasibility.py).  ``SQLiteFeasibility`` implements the planner's ``Feasibility``
protocol (attempts, successes, record, items) over an in-memory table -- ``record`` is on the
planner's hot path -- and moves rows to and from SQLite:

- per run: ``take_dirty()`` gives the rows changed since the last call, which the scheduler
  writes to ``phi_run`` as the run goes (``flush`` does the same on a connection);
- per scene: ``load(conn, scene_key)`` starts a run from the scene's aggregate (opt-in:
  ``warm_start`` in the solver configuration); ``delta()`` is what this run itself added, merged
  into ``phi_scene`` when the run ends, so a later run on the same scene can start from it.

Beside the counts, a run keeps a few successful outputs per key (``keep_sample``, bounded,
tagged JSON: ``lazytamp.planner.lazy.replay``); they are merged into ``phi_scene_samples`` with
the counts, and a warm start (``load``) brings the scene's back as ``prior_samples``; its
refinement replays those of earlier plans before sampling.

The starting rows are a *prior*: ``phi`` reads them through the planner's
``phi_with_prior`` (their weight bounded by ``prior_strength`` attempts per key, this run's own
counts at full weight), not as this run's counts; see ``lazytamp.planner.lazy.feasibility`` for
the rule and why raw counts carried across runs block A*.  The tables keep raw counts, so a
prior can be recomputed under another rule without rerunning.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterable, Iterator

from lazytamp.db import queries
from lazytamp.planner.lazy.feasibility import (
    PRIOR_STRENGTH,
    phi_with_prior,
    prior_failures_of,
    prior_proven_of,
)
from lazytamp.planner.lazy.replay import KeepsSamples, Sample, SampleShelf


class SQLiteFeasibility(KeepsSamples):
    """Attempts / successes per CG key, starting from ``base`` rows (key, attempts, successes),
    and the samples kept per key, starting from ``base_samples`` (key, ``Sample``: the prior's)."""

    def __init__(
        self,
        base: Iterable[tuple[str, int, int]] = (),
        *,
        prior_strength: float | None = None,
        base_samples: Iterable[tuple[str, Sample]] = (),
    ) -> None:
        """``prior_strength``: m of ``phi_with_prior``; None lets the run choose it."""
        self._prior_samples = SampleShelf(base_samples)
        self._samples = SampleShelf()
        self._attempts: dict[str, int] = {}
        self._successes: dict[str, int] = {}
        for key, attempts, successes in base:
            self._attempts[key] = int(attempts)
            self._successes[key] = int(successes)
        self._base = {k: (self._attempts[k], self._successes[k]) for k in self._attempts}
        self._dirty: set[str] = set()
        self._explicit = prior_strength is not None
        self._strength = prior_strength if prior_strength is not None else PRIOR_STRENGTH

    # -- the planner's Feasibility protocol
    def attempts(self, key: str) -> int:
        return self._attempts.get(key, 0)

    def successes(self, key: str) -> int:
        return self._successes.get(key, 0)

    def record(self, key: str, success: bool) -> None:
        self._attempts[key] = self._attempts.get(key, 0) + 1
        if success:
            self._successes[key] = self._successes.get(key, 0) + 1
        else:
            self._successes.setdefault(key, 0)
        self._dirty.add(key)

    def items(self) -> Iterator[tuple[str, int, int]]:
        for key, attempts in self._attempts.items():
            yield key, attempts, self._successes.get(key, 0)

    def phi(self, key: str) -> float:
        """φ of one stream-instance key: (N_success + 1) / (N_attempts + 1) of this run's own
        counts, the starting rows added as a bounded prior (``phi_with_prior``)."""
        a0, s0 = self._base.get(key, (0, 0))
        a, s = self.attempts(key) - a0, self.successes(key) - s0
        return phi_with_prior(a, s, a0, s0, self._strength)

    def prior_failures(self) -> frozenset[str]:
        return prior_failures_of(self._base)

    def prior_proven(self) -> frozenset[str]:
        return prior_proven_of(self._base)

    def resolve_prior_strength(self, strength: float) -> None:
        if not self._explicit:
            self._strength = strength

    def __len__(self) -> int:
        return len(self._attempts)

    # -- persistence
    def take_dirty(self) -> list[tuple[str, int, int]]:
        """Rows (key, attempts, successes) changed since the last call."""
        rows = [(k, self._attempts[k], self._successes.get(k, 0)) for k in sorted(self._dirty)]
        self._dirty.clear()
        return rows

    def delta(self) -> list[tuple[str, int, int]]:
        """What this run recorded on top of its starting rows."""
        out = []
        for key, attempts, successes in self.items():
            a0, s0 = self._base.get(key, (0, 0))
            if attempts - a0 or successes - s0:
                out.append((key, attempts - a0, successes - s0))
        return out

    @classmethod
    def load(cls, conn: sqlite3.Connection, scene_key: str) -> SQLiteFeasibility:
        """Start from a scene's aggregated Φ and its kept samples."""
        return cls(
            queries.phi_scene_rows(conn, scene_key),
            base_samples=queries.phi_scene_samples(conn, scene_key),
        )

    @classmethod
    def load_run(cls, conn: sqlite3.Connection, run_id: int) -> SQLiteFeasibility:
        """A finished (or running) run's Φ as stored."""
        return cls(queries.phi_run_rows(conn, run_id))

    def flush(self, conn: sqlite3.Connection, run_id: int) -> int:
        """Write the changed rows to ``phi_run`` (caller holds the transaction); returns the count."""
        rows = self.take_dirty()
        queries.upsert_phi_run(conn, run_id, rows)
        return len(rows)

    def merge_into_scene(
        self, conn: sqlite3.Connection, scene_key: str, run_id: int | None = None
    ) -> None:
        """Add this run's own counts and its kept samples to the scene's."""
        queries.merge_phi_scene(conn, scene_key, self.delta())
        queries.merge_phi_samples(conn, scene_key, self.samples(), run_id)
