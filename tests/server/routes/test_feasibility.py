"""GET /runs/{id}/feasibility and /scenes/{key}/feasibility: Φ rows with φ = (s + 1) / (a + 1)
and the stream of each key (read from the key by the planner's CG module); a run's answer
names its scene."""

from __future__ import annotations

from lazytamp.db import queries
from lazytamp.planner.lazy.cg import instance_key, output_key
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
    row = {"key": "grasp(b1)", "stream": "grasp", "attempts": 3, "successes": 1, "phi": 0.5}
    assert client.get(f"/runs/{run}/feasibility").json() == {
        "run": run,
        "scene": scene,
        "rows": [row],
        "total": 1,
        "own": [row],  # a cold run: all its own
    }
    assert client.get(f"/scenes/{scene}/feasibility").json() == {
        "scene": scene,
        "rows": [row],
        "total": 1,
    }
    assert client.get("/scenes/nowhere/feasibility").json()["total"] == 0
    assert client.get("/runs/999/feasibility").status_code == 404


def test_a_warm_runs_own_evidence_is_told_apart_from_its_prior(make_client, db):
    client = make_client(feasibility)
    _, (run,) = add_runs(db, add_problem(db))
    with db.write() as conn:
        queries.record_phi_prior(conn, run, [("grasp(b1)", 3, 1), ("ik(b1)", 2, 0)])
        queries.upsert_phi_run(conn, run, [("grasp(b1)", 5, 2)])  # two more attempts, one ok
    body = client.get(f"/runs/{run}/feasibility").json()
    assert [(r["key"], r["attempts"]) for r in body["rows"]] == [("grasp(b1)", 5), ("ik(b1)", 2)]
    assert [(r["key"], r["attempts"], r["successes"]) for r in body["own"]] == [("grasp(b1)", 2, 1)]


def test_each_row_names_the_stream_of_its_key(make_client, db):
    client = make_client(feasibility)
    _, (run,) = add_runs(db, add_problem(db))
    grasp = instance_key("sample-grasp", ["b1"])
    ik = instance_key("ik", ["b1", "p1", output_key(grasp, 0)])
    test = instance_key("test-cfree", [output_key(ik, 0), "b2"])
    with db.write() as conn:
        queries.upsert_phi_run(conn, run, [(grasp, 2, 2), (ik, 4, 1), (test, 1, 0), ("odd", 1, 1)])
    rows = client.get(f"/runs/{run}/feasibility").json()["rows"]
    assert {r["key"]: r["stream"] for r in rows} == {
        grasp: "sample-grasp",
        ik: "ik",
        test: "test-cfree",
        "odd": None,
    }
