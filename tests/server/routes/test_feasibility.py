"""GET /runs/{id}/feasibility and /scenes/{key}/feasibility: Φ rows with φ = (s + 1) / (a + 1)."""

from __future__ import annotations

from lazytamp.db import queries
from lazytamp.server.routes import feasibility

from .conftest import add_problem, add_runs


def test_run_and_scene_phi(make_client, db):
    client = make_client(feasibility)
    pid = add_problem(db)
    _, (run,) = add_runs(db, pid)
    scene = queries.get_problem(db.read(), pid)["scene_key"]
    with db.write() as conn:
        queries.upsert_phi_run(conn, run, [("grasp(b1)", 3, 1)])
        queries.merge_phi_scene(conn, scene, [("grasp(b1)", 3, 1)])
    row = {"key": "grasp(b1)", "attempts": 3, "successes": 1, "phi": 0.5}
    assert client.get(f"/runs/{run}/feasibility").json() == {"run": run, "rows": [row], "total": 1}
    assert client.get(f"/scenes/{scene}/feasibility").json() == {
        "scene": scene,
        "rows": [row],
        "total": 1,
    }
    assert client.get("/scenes/nowhere/feasibility").json()["total"] == 0
    assert client.get("/runs/999/feasibility").status_code == 404
