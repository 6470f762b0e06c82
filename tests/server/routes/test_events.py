"""GET /runs/{id}/events: stored events as SSE frames from ``since`` / Last-Event-ID, then
``end`` with the final status; 404 for an unknown run."""

from __future__ import annotations

from lazytamp.db import queries
from lazytamp.server.routes import events

from .conftest import add_problem, add_runs


def _finished_run_with_events(db) -> int:
    _, (run,) = add_runs(db, add_problem(db))
    with db.write() as conn:
        queries.claim_next_run(conn)
        queries.insert_events(
            conn, run, 0, [{"kind": "search_started", "t": 1.0}, {"kind": "tick", "t": 2.0}]
        )
        queries.finish_run(conn, run, status="solved", message="solved")
    return run


def test_replays_stored_events_then_ends(make_client, db):
    client = make_client(events)
    run = _finished_run_with_events(db)
    text = client.get(f"/runs/{run}/events").text
    assert text.index("id: 0\nevent: search_started") < text.index("id: 1\nevent: tick")
    assert text.rstrip().endswith(f'data: {{"run": {run}, "status": "solved"}}')
    resumed = client.get(f"/runs/{run}/events", headers={"Last-Event-ID": "0"}).text
    assert "search_started" not in resumed and "id: 1\nevent: tick" in resumed
    assert "search_started" not in client.get(f"/runs/{run}/events?since=1").text


def test_unknown_run_is_404(make_client):
    r = make_client(events).get("/runs/999/events")
    assert r.status_code == 404 and "999" in r.json()["detail"]
