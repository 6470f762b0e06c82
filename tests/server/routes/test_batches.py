"""/batches: the list (newest first, counts per status), one batch's counts per status, its
runs grouped by configuration (solved times for the solve-rate curves) and its runs as CSV;
404 for an unknown batch."""

from __future__ import annotations

import csv
import io
import json

from lazytamp.db import queries
from lazytamp.server.routes import batches

from .conftest import add_problem, add_runs


def test_batch_summary_and_unknown_batch(make_client, db):
    client = make_client(batches)
    batch, ids = add_runs(db, add_problem(db), n=3)
    body = client.get(f"/batches/{batch}").json()
    assert body["id"] == batch and body["total"] == 3 and body["done"] == 0
    assert body["counts"]["queued"] == 3 and not body["finished"]
    r = client.get("/batches/999")
    assert r.status_code == 404 and "999" in r.json()["detail"]


def _finish(db, run_id, status, seconds, stats=None):
    with db.write() as conn:
        conn.execute("UPDATE runs SET status = 'running', started = 0 WHERE id = ?", (run_id,))
        queries.finish_run(
            conn, run_id, status=status, message=status, planner_seconds=seconds, stats=stats
        )


def _two_config_batch(db):
    """2 problems x 2 configurations (the default, then beam) x 1 seed; 3 of 4 runs finish."""
    p1, p2 = add_problem(db, name="a"), add_problem(db, name="b")
    default, beam = json.dumps({"search": "bfs"}), json.dumps({"search": "beam"})
    with db.write() as conn:
        specs = [(p, c, 0) for p in (p1, p2) for c in (default, beam)]
        batch, ids = queries.create_batch(conn, specs, 30.0)
    _finish(db, ids[0], "solved", 2.5, {"expansions": 7, "skeletons": 2})
    _finish(db, ids[1], "failed", 30.0)
    _finish(db, ids[2], "solved", 1.5)
    return batch, ids, (p1, p2)


def test_list_batches_newest_first_with_counts(make_client, db):
    client = make_client(batches, max_page=5)
    assert client.get("/batches").json() == {"batches": [], "total": 0}
    first, _ = add_runs(db, add_problem(db), n=2)
    second, _, _ = _two_config_batch(db)
    body = client.get("/batches").json()
    assert body["total"] == 2 and [b["id"] for b in body["batches"]] == [second, first]
    newest = body["batches"][0]
    assert newest["size"] == 4 and newest["configs"] == 2 and newest["time_limit"] == 30.0
    assert newest["counts"] == {
        "queued": 1,
        "running": 0,
        "solved": 2,
        "failed": 1,
        "cancelled": 0,
        "interrupted": 0,
    }
    assert body["batches"][1]["counts"]["queued"] == 2 and body["batches"][1]["configs"] == 1
    page = client.get("/batches", params={"limit": 1, "offset": 1}).json()
    assert page["total"] == 2 and [b["id"] for b in page["batches"]] == [first]
    assert client.get("/batches", params={"limit": 6}).status_code == 422


def test_batch_configs_group_runs_in_request_order(make_client, db):
    client = make_client(batches)
    batch, _, _ = _two_config_batch(db)
    body = client.get(f"/batches/{batch}/configs").json()
    assert body["batch"] == batch
    default, beam = body["configs"]
    assert [default["index"], beam["index"]] == [0, 1]
    assert default["config"] == {"search": "bfs"} and beam["config"] == {"search": "beam"}
    assert default["total"] == 2 and default["counts"]["solved"] == 2
    assert default["solved_seconds"] == [1.5, 2.5]  # ascending
    assert beam["counts"]["failed"] == 1 and beam["counts"]["queued"] == 1
    assert beam["solved_seconds"] == []
    r = client.get("/batches/999/configs")
    assert r.status_code == 404 and "999" in r.json()["detail"]


def test_batch_csv_has_one_row_per_run(make_client, db):
    client = make_client(batches)
    batch, ids, (p1, p2) = _two_config_batch(db)
    r = client.get(f"/batches/{batch}/runs.csv")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    assert f'filename="batch-{batch}-runs.csv"' in r.headers["content-disposition"]
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert list(rows[0]) == list(queries.BATCH_CSV_COLUMNS)
    assert [int(x["run"]) for x in rows] == ids
    assert [int(x["problem"]) for x in rows] == [p1, p1, p2, p2]
    assert [x["problem_name"] for x in rows] == ["a", "a", "b", "b"]
    assert [int(x["config_index"]) for x in rows] == [0, 1, 0, 1]
    assert json.loads(rows[1]["config"]) == {"search": "beam"}
    assert [x["status"] for x in rows] == ["solved", "failed", "solved", "queued"]
    assert rows[0]["planner_seconds"] == "2.5" and rows[0]["expansions"] == "7"
    assert rows[3]["planner_seconds"] == "" and rows[3]["expansions"] == ""
    assert client.get("/batches/999/runs.csv").status_code == 404
