"""The event budget alone (db/event_budget.py): a small run is stored untouched, a run past
its budget keeps its solution and its last summary, the bounds are checked."""

from __future__ import annotations

import collections
import json

import pytest

from lazytamp.db.event_budget import SUMMARY, EventBudget, EventLimit, row_bytes
from tests.db.flood import flood_events


def _admit(budget: EventBudget, events: list[dict], batch: int = 500) -> list:
    rows = []
    for i in range(0, len(events), batch):
        rows.extend(budget.admit(events[i : i + batch]))
    return rows + budget.close()


def test_a_run_under_half_its_budget_is_stored_untouched():
    events = list(flood_events(100))
    rows = _admit(EventBudget(EventLimit(events=2 * len(events) + 2)), events)
    assert [json.loads(p) for _, _, p in rows] == events


def test_no_budget_stores_everything():
    events = list(flood_events(300))
    assert len(_admit(EventBudget(EventLimit(events=0)), events)) == len(events)


def test_a_full_budget_keeps_the_solution_and_the_counts():
    events = list(flood_events(2_000, dt=1e-6))  # 54,000 events in a twentieth of a second
    limit = EventLimit(events=1_000, bytes=1 << 20, interval=0.0)
    rows = _admit(EventBudget(limit), events)
    assert len(rows) <= 1_000 and sum(row_bytes(r) for r in rows) <= 1 << 20
    kinds = [k for k, _, _ in rows]
    assert "solved" in kinds and kinds[kinds.index("solved") - 1] == "skeleton_found"
    assert kinds[-1] == SUMMARY
    stored = collections.Counter(
        k for k, _, p in rows if k != SUMMARY and not json.loads(p).get("coalesced")
    )
    for _, _, p in rows:
        if json.loads(p)["kind"] == SUMMARY:
            stored.update(json.loads(p)["kinds"])
    assert stored == collections.Counter(e["kind"] for e in events)


def test_a_worker_drop_report_is_counted_into_the_summary():
    events = list(flood_events(400))
    drop = {"kind": "events_dropped", "t": 2_000.0, "count": 7, "kinds": {"stream_evaluated": 7}}
    budget = EventBudget(EventLimit(events=1_000, bytes=1 << 20))
    rows = _admit(budget, [*events, drop])
    summaries = [json.loads(p) for k, _, p in rows if k == SUMMARY]
    assert sum(s.get("dropped", {}).get("stream_evaluated", 0) for s in summaries) == 7


@pytest.mark.parametrize(
    "bad",
    [{"events": -1}, {"events": 5}, {"bytes": 1000}, {"interval": float("nan")}],
)
def test_bad_limits_are_refused(bad):
    with pytest.raises(ValueError, match="event"):
        EventLimit(**bad)
