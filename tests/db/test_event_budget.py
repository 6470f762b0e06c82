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


def _invariant(rows: list, events: list[dict]) -> list[dict]:
    """Stored events (less the coalesced and re-stored copies) and the summaries' counts add
    up to the events fed; returns the summaries."""
    counted: collections.Counter[str] = collections.Counter()
    summaries = []
    for kind, _, payload in rows:
        e = json.loads(payload)
        if kind == SUMMARY:
            summaries.append(e)
            counted.update(e["kinds"])
        elif not e.get("coalesced") and not e.get("summarized"):
            counted[kind] += 1
    assert counted == collections.Counter(e["kind"] for e in events)
    return summaries


def _node(t: float) -> dict:
    return {
        "kind": "node_expanded",
        "t": t,
        "node_id": 0,
        "parent_id": None,
        "action": None,
        "depth": 0,
        "priority": 0.0,
        "children": 1,
    }


def test_a_solution_counted_in_an_earlier_summary_is_stored_without_counting_twice():
    def found(sid: int, t: float) -> dict:
        return {
            "kind": "skeleton_found",
            "t": t,
            "skeleton_id": sid,
            "node_id": 1,
            "actions": ["(a)"],
            "cg": [],
        }

    def evaluated(sid: int, t: float) -> dict:
        return {
            "kind": "stream_evaluated",
            "t": t,
            "skeleton_id": sid,
            "stream": "s",
            "cg_key": "k",
            "inputs": [],
            "outputs": None,
            "error": None,
        }

    batches = [
        [_node(0.0)] * 10,  # half the budget: stored as they come
        [
            _node(0.1),
            found(0, 0.2),
            {"kind": "refinement_started", "t": 0.2, "skeleton_id": 0},
            {
                "kind": "refinement_failed",
                "t": 0.3,
                "skeleton_id": 0,
                "action_index": 0,
                "action": "(a)",
            },
        ],  # the first skeleton at node 1: stored whole
        [found(1, 0.5), evaluated(1, 0.6)],  # not due: counted, held back
        [evaluated(1, 1.5)],  # a summary is due: skeleton 1's count goes out in it
        [{"kind": "solved", "t": 1.6, "skeleton_id": 1, "actions": ["(a)"]}],
    ]
    budget = EventBudget(EventLimit(events=20, bytes=1 << 20, interval=1.0))
    rows = [r for b in batches for r in budget.admit(b)] + budget.close()
    summaries = _invariant(rows, [e for b in batches for e in b])
    assert len(summaries) == 2 and summaries[-1]["kinds"] == {
        "skeleton_found": 1,
        "stream_evaluated": 2,
    }
    tail = [json.loads(p) for _, _, p in rows[-2:]]
    assert tail[0]["kind"] == "skeleton_found" and tail[0]["skeleton_id"] == 1
    assert tail[0]["summarized"] is True and tail[1]["kind"] == "solved"
