"""The per-run event budget: which of a run's events (planner/events.py) the store keeps.

LAZY (paper, Algorithm 1) emits one event per step: a run whose refinements fail in
microseconds (a blocked placement planned without feedback: the same skeleton found and
refined again and again) emits some 80,000 events a second, 13 MB of JSON.  Stored as they come, one such run filled
hundreds of megabytes.  So each run has a budget, ``limit.events`` events and
``limit.bytes`` bytes of file taken by them (``row_bytes``), and past half of it the store
thins the stream out:

- until half the budget is used, every event is stored (a small run is untouched);
- past half, ``node_expanded`` events are not stored (the search tree, ``nodes``, is still
  built from every one of them: ``queries.apply_tree_events`` sees all events), and a
  skeleton's refinement -- its ``skeleton_found``, ``refinement_started``, every
  ``stream_evaluated`` and its ``refinement_failed`` -- is stored whole for the first skeleton
  found at each node and then for at most one skeleton per ``limit.interval`` seconds; the
  other refinements are counted; ``feasibility_updated`` is coalesced: the latest counts of
  each CG key changed are stored with each summary (Φ itself, ``phi_run``, is written from
  every update and from the run's final table, so it is complete regardless);
- what is not stored is counted in ``events_summarized`` events, stored at most once per
  ``limit.interval`` seconds of the run and at its end: how many events of each kind, how
  many skeletons, and per CG key the stream evaluations and failures they stood for (the
  ``limit.summary_keys`` keys evaluated most; ``streams_omitted`` says how many more);
- the ``solved`` event is always stored, with the solved skeleton's ``skeleton_found`` just
  before it when that one was counted (the solution's skeleton and CG stay readable; marked
  ``summarized: true`` when a summary already counted it);
- at the budget (events or bytes, less a small reserve for the solution and the last
  summary) nothing more is stored but the solution and the final summary.

So a run's stored events never exceed the budget, every refinement that is stored is stored
whole (its failures name their stream instances, as the page and the 3D view draw them), and
the counts of everything left out are stored too.  Only stored events are relayed to live
subscribers (server/sse.py): a stream resumed from the store shows the same events as the
live one.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from lazytamp.db.queries import EventRow, dumps

SUMMARY = "events_summarized"
ROW_OVERHEAD = 24  # bytes a stored event takes besides its kind and payload (key, t, header)
PAGE = 4096  # SQLite's page size (the default; the store does not change it)
_MAX_LOCAL = (PAGE - 12) * 64 // 255 - 23  # the most of a row kept on its b-tree page ...
_MIN_LOCAL = (PAGE - 12) * 32 // 255 - 23  # ... and the least, when the rest overflows
FILL = 1.15  # b-tree pages are not full: bytes of file per byte of row kept on its page
RESERVE_EVENTS = 4  # kept for the end: a held skeleton_found, solved, the final summary
RESERVE_BYTES = 256 * 1024


@dataclass(frozen=True)
class EventLimit:
    """A run's event budget: at most ``events`` stored events of at most ``bytes`` bytes in
    all; past half of it, a summary and a sampled refinement at most every ``interval``
    seconds of the run.  ``events == 0``: no budget (every event stored)."""

    events: int = 100_000
    bytes: int = 45_000_000  # of file (``row_bytes``): under 50 MB with the nodes and Φ
    interval: float = 1.0
    summary_keys: int = 200

    def __post_init__(self) -> None:
        if self.events < 0 or self.bytes < 0:
            raise ValueError(f"event budget must be >= 0, got {self.events} / {self.bytes} bytes")
        if self.events and self.events <= 2 * RESERVE_EVENTS:
            raise ValueError(f"event budget must be 0 or > {2 * RESERVE_EVENTS}: {self.events}")
        if self.events and self.bytes <= 2 * RESERVE_BYTES:
            raise ValueError(f"event budget bytes must be > {2 * RESERVE_BYTES}: {self.bytes}")
        if not (self.interval >= 0 and math.isfinite(self.interval)):
            raise ValueError(f"event summary interval must be >= 0 s, got {self.interval}")


def row_of(event: dict[str, Any]) -> EventRow:
    """An event as a row to store: (kind, t, JSON payload)."""
    return str(event.get("kind", "event")), float(event.get("t") or 0.0), dumps(event)


def row_bytes(row: EventRow) -> int:
    """The bytes of file a stored event takes, as SQLite lays out the ``events`` table (a
    WITHOUT ROWID b-tree): a row up to ``_MAX_LOCAL`` bytes on its page, a longer one's
    rest on overflow pages of its own, each a whole page (so a 2 kB event takes some 4.5 kB).
    An estimate, within some 15 % of the file's growth."""
    size = len(row[2]) + len(row[0]) + ROW_OVERHEAD
    if size <= _MAX_LOCAL:
        return int(size * FILL)
    local = _MIN_LOCAL + (size - _MIN_LOCAL) % (PAGE - 4)
    if local > _MAX_LOCAL:
        local = _MIN_LOCAL
    overflow = -(-(size - local) // (PAGE - 4))
    return int(local * FILL) + overflow * PAGE


class EventBudget:
    """The budget of one run: ``admit`` each batch of its events as they arrive (in order),
    store the rows it returns; ``close`` at the run's end gives the last rows to store."""

    def __init__(self, limit: EventLimit) -> None:
        self.limit = limit
        self.stored = 0  # rows stored so far (those admit / close returned)
        self.bytes = 0
        self.summarized = 0  # events counted instead of stored, in all
        self._sampled: set[Any] = set()  # skeletons whose refinement is being stored whole
        self._nodes: set[Any] = set()  # nodes with a stored skeleton_found
        self._sample_t = -math.inf  # when the last sampled refinement began
        self._held: dict[str, Any] | None = None  # the latest skeleton_found not stored
        self._held_counted = False  # ... and its count is in an earlier summary
        self._phi: dict[str, dict[str, Any]] = {}  # latest feasibility_updated per key
        self._kinds: collections.Counter[str] = collections.Counter()
        self._keys: dict[str, list[Any]] = {}  # cg_key -> [stream, evaluations, failures]
        self._dropped: collections.Counter[str] = collections.Counter()
        self._skeletons = 0
        self._first_t: float | None = None  # the first event counted since the last summary
        self._last_t = 0.0
        self._summary_t: float | None = None  # when the last summary was stored

    # ------------------------------------------------------------------ phases
    def _full(self) -> bool:
        limit = self.limit
        return not limit.events or (2 * self.stored < limit.events and 2 * self.bytes < limit.bytes)

    def _fits(self, row: EventRow, reserve: bool) -> bool:
        """Whether ``row`` fits the budget (``reserve``: it may use the reserve too)."""
        limit = self.limit
        if not limit.events:
            return True
        events = limit.events - (0 if reserve else RESERVE_EVENTS)
        space = limit.bytes - (0 if reserve else RESERVE_BYTES)
        return self.stored + 1 <= events and self.bytes + row_bytes(row) <= space

    # ------------------------------------------------------------------ admitting
    def admit(self, events: Sequence[dict[str, Any]]) -> list[EventRow]:
        """The rows to store of a batch of the run's events (in order), summaries and
        coalesced Φ updates among them where they are due."""
        out: list[EventRow] = []
        for e in events:
            t = e.get("t")
            if isinstance(t, int | float) and math.isfinite(t):
                self._last_t = float(t)
            if not self._full():
                self._thinned(out, e)
            elif self._store(out, row_of(e)):
                if e.get("kind") == "skeleton_found":
                    self._nodes.add(e.get("node_id"))
            else:  # one event larger than half the budget
                self._count(str(e.get("kind")))
        if not self._full():
            self._maybe_summary(out)
        return out

    def close(self) -> list[EventRow]:
        """The last rows of the run: what is still coalesced or counted."""
        out: list[EventRow] = []
        self._summary(out, final=True)
        return out

    def _store(self, out: list[EventRow], row: EventRow, reserve: bool = False) -> bool:
        if not self._fits(row, reserve):
            return False
        out.append(row)
        self.stored += 1
        self.bytes += row_bytes(row)
        return True

    def _thinned(self, out: list[EventRow], e: dict[str, Any]) -> None:
        kind = e.get("kind")
        sid = e.get("skeleton_id")
        if kind == "skeleton_found":
            node = e.get("node_id")
            due = self._last_t - self._sample_t >= self.limit.interval
            if (node not in self._nodes or due) and self._sample(out, e):
                return
            self._held, self._held_counted = e, False
        elif kind == "solved":
            held = self._held
            if sid not in self._sampled and held is not None and held.get("skeleton_id") == sid:
                self._held = None
                if self._held_counted:  # stored again, marked so it is not counted twice
                    self._store(out, row_of({**held, "summarized": True}), reserve=True)
                else:
                    self._uncount("skeleton_found")
                    self._summary(out)
                    if not self._store(out, row_of(held), reserve=True):
                        self._count("skeleton_found")
            if self._store(out, row_of(e), reserve=True):
                self._sampled.discard(sid)
                return
        elif kind in ("refinement_started", "stream_evaluated", "refinement_failed"):
            if sid in self._sampled:
                if kind == "refinement_failed":
                    self._sampled.discard(sid)
                if self._store(out, row_of(e)):
                    return
            if kind == "stream_evaluated":
                self._count_stream(e)
            elif kind == "refinement_failed" and self._held is not None:
                if self._held.get("skeleton_id") == sid:
                    self._held = None
        elif kind == "feasibility_updated":
            self._phi[str(e.get("cg_key"))] = e
        elif kind == "events_dropped":
            kinds = e.get("kinds")
            if isinstance(kinds, dict):
                self._dropped.update({str(k): int(v) for k, v in kinds.items()})
        elif kind != "node_expanded" and self._store(out, row_of(e)):
            return  # a kind this budget does not know: stored while the budget lasts
        self._count(str(kind))

    def _sample(self, out: list[EventRow], e: dict[str, Any]) -> bool:
        """Store a skeleton_found whose refinement is then stored whole (False: no room)."""
        row = row_of(e)
        self._summary(out)
        if not self._store(out, row):
            return False
        self._sampled.add(e.get("skeleton_id"))
        self._nodes.add(e.get("node_id"))
        self._sample_t = self._last_t
        self._held = None
        return True

    def _count(self, kind: str) -> None:
        self._kinds[kind] += 1
        self.summarized += 1
        if kind == "skeleton_found":
            self._skeletons += 1
        if self._first_t is None:
            self._first_t = self._last_t

    def _uncount(self, kind: str) -> None:
        self._kinds[kind] -= 1
        if not self._kinds[kind]:
            del self._kinds[kind]
        self.summarized -= 1
        if kind == "skeleton_found":
            self._skeletons -= 1

    def _count_stream(self, e: dict[str, Any]) -> None:
        key = str(e.get("cg_key"))
        entry = self._keys.get(key)
        if entry is None:
            entry = self._keys[key] = [e.get("stream"), 0, 0]
        entry[1] += 1
        if e.get("outputs") is None:
            entry[2] += 1

    # ------------------------------------------------------------------ summaries
    def _maybe_summary(self, out: list[EventRow]) -> None:
        if self._summary_t is None:
            self._summary_t = self._first_t if self._first_t is not None else self._last_t
        if self._last_t - self._summary_t >= self.limit.interval:
            self._summary(out)

    def _summary(self, out: list[EventRow], final: bool = False) -> None:
        """Store the coalesced Φ updates and the counts since the last summary (while the
        budget lasts; the final one may use the reserve)."""
        while self._phi and self._fits((SUMMARY, 0.0, ""), reserve=False):
            key, e = next(iter(self._phi.items()))
            if not self._store(out, row_of({**e, "coalesced": True})):
                break
            del self._phi[key]
        if not self._kinds and not self._dropped:
            return
        if not final and not self._fits((SUMMARY, 0.0, ""), reserve=False):
            return  # no room: the counts go on to the final summary
        event = self.summary_event()
        if self._store(out, row_of(event), reserve=final):
            self._held_counted = self._held is not None
            self._kinds.clear()
            self._keys.clear()
            self._dropped.clear()
            self._skeletons = 0
            self._first_t = None
            self._summary_t = self._last_t

    def summary_event(self) -> dict[str, Any]:
        """The ``events_summarized`` event of what was counted since the last one."""
        ranked = sorted(self._keys.items(), key=lambda kv: (-kv[1][1], kv[0]))
        shown = ranked[: self.limit.summary_keys]
        event: dict[str, Any] = {
            "kind": SUMMARY,
            "t": self._last_t,
            "since": self._first_t if self._first_t is not None else self._last_t,
            "count": sum(self._kinds.values()),
            "kinds": dict(sorted(self._kinds.items())),
            "skeletons": self._skeletons,
            "streams": [
                {"cg_key": k, "stream": v[0], "evaluations": v[1], "failures": v[2]}
                for k, v in shown
            ],
            "streams_omitted": len(ranked) - len(shown),
        }
        if self._dropped:
            event["dropped"] = dict(sorted(self._dropped.items()))
        return event


def summarized_counts(payloads: Iterable[dict[str, Any]]) -> collections.Counter[str]:
    """Events per kind that ``events_summarized`` payloads stand for, added up."""
    total: collections.Counter[str] = collections.Counter()
    for p in payloads:
        total.update(p.get("kinds") or {})
    return total
