"""The query module: problems, batches, the run queue, events -> search tree, Φ, recovery."""

from __future__ import annotations

import pytest

from lazytamp.db import Database
from lazytamp.db import queries as q


def doc(name="p", family="growing", split="train", scene=None):
    return {
        "domain": "pickplace2d",
        "name": name,
        "family": family,
        "split": split,
        "seed": 1,
        "scene": scene if scene is not None else {"n": 1},
        "init": [],
        "goal": [["on", "a", "b"]],
    }


@pytest.fixture
def db(tmp_path):
    d = Database(tmp_path / "q.db")
    yield d
    d.close()


def test_problems_roundtrip_filter_and_page(db):
    with db.write() as conn:
        ids = [
            q.insert_problem(conn, doc(f"p{i}", split="train" if i % 2 else "test"))
            for i in range(5)
        ]
    rows, total = q.list_problems(db.read(), split="train", limit=1, offset=1)
    assert total == 2 and [r["id"] for r in rows] == [ids[3]]
    got = q.get_problem(db.read(), ids[0])
    assert got["document"]["name"] == "p0" and got["split"] == "test"
    assert q.get_problem(db.read(), 12345) is None
    with db.write() as conn:
        assert q.delete_problem(conn, ids[0])
        assert not q.delete_problem(conn, ids[0])


def test_scene_key_depends_on_scene_only():
    assert q.scene_key("d", {"a": 1, "b": 2}) == q.scene_key("d", {"b": 2, "a": 1})
    assert q.scene_key("d", {"a": 1}) != q.scene_key("d", {"a": 2})
    assert q.scene_key("d", {"a": 1}) != q.scene_key("e", {"a": 1})


def _batch(db, n=3, time_limit=5.0):
    with db.write() as conn:
        pid = q.insert_problem(conn, doc())
        return pid, q.create_batch(conn, [(pid, '{"n_max":3}', s) for s in range(n)], time_limit)


def test_queue_claims_oldest_and_finishes(db):
    pid, (batch, ids) = _batch(db)
    with db.write() as conn:
        run = q.claim_next_run(conn, worker_pid=4242)
    assert run is not None and run.id == ids[0] and run.config_json == '{"n_max":3}'
    assert run.document["name"] == "p" and run.seed == 0 and run.time_limit == 5.0
    stored = q.get_run(db.read(), ids[0])
    assert stored["status"] == "running" and stored["worker_pid"] == 4242
    with db.write() as conn:
        assert q.finish_run(
            conn,
            ids[0],
            status="solved",
            message="ok",
            planner_seconds=0.5,
            stats={"expansions": 3, "h": float("inf")},
            plan={"actions": []},
        )
        assert not q.finish_run(conn, ids[0], status="failed", message="again")  # not running
    run = q.get_run(db.read(), ids[0])
    assert (
        run["status"] == "solved" and run["stats"]["h"] is None and run["plan"] == {"actions": []}
    )
    summary = q.batch_summary(db.read(), batch)
    assert summary["total"] == 3 and summary["done"] == 1 and not summary["finished"]
    assert summary["counts"]["solved"] == 1 and summary["median_seconds"] == 0.5
    rows, total = q.list_runs(db.read(), status="queued")
    assert total == 2 and [r["id"] for r in rows] == ids[1:]


def test_cancel_queued_and_running(db):
    _, (_, ids) = _batch(db)
    with db.write() as conn:
        assert q.request_cancel(conn, ids[2]) == "cancelled"
        q.claim_next_run(conn)
        assert q.request_cancel(conn, ids[0]) == "running"
        assert q.request_cancel(conn, 999) is None
    assert q.get_run(db.read(), ids[0])["cancel_requested"] is True
    assert q.get_run(db.read(), ids[0])["config"] == {"n_max": 3}  # the stored JSON, parsed
    with db.write() as conn:
        assert q.cancel_requested(conn, ids[0]) and q.cancel_requested(conn, ids[2])
        assert not q.cancel_requested(conn, ids[1]) and not q.cancel_requested(conn, 999)
    with db.write() as conn:  # the cancelled run is never claimed
        assert q.claim_next_run(conn).id == ids[1]
        assert q.claim_next_run(conn) is None


def test_recover_interrupted_requeues_once(db):
    _, (_, ids) = _batch(db, n=1)
    for expected in (["queued"], ["interrupted"]):
        with db.write() as conn:
            q.claim_next_run(conn)
            q.recover_interrupted(conn, max_requeues=1)
        assert [q.get_run(db.read(), ids[0])["status"]] == expected
    run = q.get_run(db.read(), ids[0])
    assert run["interruptions"] == 2 and run["attempts"] == 2


def test_a_run_lost_with_its_worker_is_requeued_once(db):
    _, (_, ids) = _batch(db, n=2)
    for expected in ("queued", "interrupted"):
        with db.write() as conn:
            assert q.claim_next_run(conn).id == ids[0]
            assert q.requeue_lost_run(conn, ids[0], 1, "its node died") == expected
    run = q.get_run(db.read(), ids[0])
    assert run["interruptions"] == 2 and run["attempts"] == 2 and run["finished"] is not None
    assert "its node died" in run["message"] and "not queued again" in run["message"]
    with db.write() as conn:  # a cancel requested before the loss wins; a queued run is left
        assert q.requeue_lost_run(conn, ids[1], 1, "gone") == "queued"
        assert q.claim_next_run(conn).id == ids[1]
        q.request_cancel(conn, ids[1])
        assert q.requeue_lost_run(conn, ids[1], 1, "gone") == "cancelled"
        assert q.requeue_lost_run(conn, 999, 1, "gone") is None


def test_a_graceful_stop_requeues_without_spending_the_budget(db):
    _, (_, ids) = _batch(db, n=1)
    for _ in range(3):
        with db.write() as conn:
            q.claim_next_run(conn)
            assert q.recover_interrupted(conn, max_requeues=1, graceful=True) == ([ids[0]], [])
    run = q.get_run(db.read(), ids[0])
    assert run["status"] == "queued" and run["interruptions"] == 0 and run["attempts"] == 3
    assert "queued again" in run["message"]
    with db.write() as conn:  # a kill afterwards still has its one requeue
        q.claim_next_run(conn)
        assert q.recover_interrupted(conn, max_requeues=1) == ([ids[0]], [])


def test_claim_clears_an_earlier_attempt(db):
    _, (_, ids) = _batch(db, n=1)
    with db.write() as conn:
        q.claim_next_run(conn)
        q.insert_events(
            conn,
            ids[0],
            0,
            [
                {
                    "kind": "node_expanded",
                    "t": 1.0,
                    "node_id": 0,
                    "parent_id": None,
                    "action": None,
                    "depth": 0,
                    "priority": 1.0,
                    "children": 2,
                }
            ],
        )
        q.upsert_phi_run(conn, ids[0], [("k", 1, 0)])
        q.recover_interrupted(conn, 1)
        q.claim_next_run(conn)
    assert q.count_events(db.read(), ids[0]) == 0
    assert q.tree_nodes(db.read(), ids[0])[1] == 0 and q.phi_run_rows(db.read(), ids[0]) == []


def _expanded(node, parent, depth, prio=1.0, action=None):
    return {
        "kind": "node_expanded",
        "t": 0.0,
        "node_id": node,
        "parent_id": parent,
        "action": action,
        "depth": depth,
        "priority": prio,
        "children": 1,
    }


def test_events_build_the_search_tree(db):
    _, (_, ids) = _batch(db, n=1)
    run = ids[0]
    events = [
        _expanded(0, None, 0),
        _expanded(1, 0, 1, 2.0, "(pick a)"),
        _expanded(2, 0, 1, 2.5, "(pick b)"),
        {
            "kind": "skeleton_found",
            "t": 0,
            "skeleton_id": 0,
            "node_id": 3,
            "actions": ["(pick a)", "(place a b)"],
            "cg": [],
        },
        {
            "kind": "refinement_failed",
            "t": 0,
            "skeleton_id": 0,
            "action_index": 1,
            "action": "(place a b)",
        },
        _expanded(1, 0, 1, float("inf"), "(pick a)"),  # re-expanded after feedback
        {
            "kind": "skeleton_found",
            "t": 0,
            "skeleton_id": 1,
            "node_id": 4,
            "actions": ["(pick b)", "(place b a)"],
            "cg": [],
        },
        {"kind": "solved", "t": 0, "skeleton_id": 1, "actions": ["(pick b)", "(place b a)"]},
    ]
    with db.write() as conn:
        stored = q.insert_events(conn, run, 0, events[:4])
        q.insert_events(conn, run, 4, events[4:])
    assert [s for s, _, _ in stored] == [0, 1, 2, 3]
    nodes = {n["node_id"]: n for n in q.tree_nodes(db.read(), run)[0]}
    assert nodes[3]["status"] == "failed" and nodes[4]["status"] == "refined"
    assert nodes[1]["priority"] == float("inf") and nodes[1]["status"] == "expanded"
    assert nodes[2]["parent_id"] == 0 and nodes[3]["depth"] == 2
    assert [s for s, _, _ in q.events_since(db.read(), run, 5)] == [5, 6, 7]
    roots = q.nested_tree(db.read(), run, max_depth=1)
    assert [r["node_id"] for r in roots] == [0]
    # a skeleton's node (returned by the search unexpanded) sits under the node of its actions
    assert nodes[3]["parent_id"] == 1 and nodes[4]["parent_id"] == 2
    (deep,) = q.nested_tree(db.read(), run, 2)
    assert [[g["node_id"] for g in c["children_nodes"]] for c in deep["children_nodes"]] == [
        [3],
        [4],
    ]
    assert [c["node_id"] for c in roots[0]["children_nodes"]] == [1, 2]
    shallow = q.nested_tree(db.read(), run, max_depth=0)
    assert shallow[0]["children_nodes"] == [] and shallow[0]["truncated"] is True


def test_phi_per_run_and_merged_per_scene(db):
    with db.write() as conn:
        q.upsert_phi_run(conn, _batch(db, n=1)[1][1][0], [("grasp(b1)", 3, 1)])
    with db.write() as conn:
        q.merge_phi_scene(conn, "s", [("grasp(b1)", 3, 1), ("ik(x)", 0, 0)])
        q.merge_phi_scene(conn, "s", [("grasp(b1)", 2, 2)])
    assert q.phi_scene_rows(db.read(), "s") == [("grasp(b1)", 5, 3)]


def test_models_table(db):
    with db.write() as conn:
        mid = q.add_model(conn, "gat", "policy", "/tmp/m.pt", {"epochs": 3})
    assert q.list_models(db.read(), "policy")[0]["id"] == mid
    assert q.list_models(db.read())[0]["metadata"] == {"epochs": 3}


def test_the_json_page_of_runs_is_the_listing(db):
    """``list_runs_json`` is ``list_runs`` as JSON for every filter and order, with the stored
    configuration and statistics parsed, and non-finite floats (an infinite column, NaN in an
    older row's stored text) written as null."""
    import json

    pid, (batch, ids) = _batch(db, n=4)
    with db.write() as conn:
        q.claim_next_run(conn, worker_pid=7)
        q.finish_run(
            conn,
            ids[0],
            status="solved",
            message="ok",
            planner_seconds=0.25,
            stats={"expansions": 3},
        )
        q.request_cancel(conn, ids[3])
        conn.execute("UPDATE runs SET wall_seconds = ? WHERE id = ?", (float("inf"), ids[0]))
        conn.execute("UPDATE runs SET stats = ? WHERE id = ?", ('{"h": NaN, "e": 1}', ids[1]))
    conn = db.read()
    for kwargs in (
        {},
        {"status": "queued"},
        {"batch": batch, "descending": True},
        {"problem": pid, "limit": 2, "offset": 1},
        {"status": "solved"},
        {"problem": pid + 1},
    ):
        rows, total = q.list_runs(conn, **kwargs)
        page = json.loads(q.list_runs_json(conn, **kwargs))
        assert page["total"] == total and len(page["runs"]) == len(rows)
        for got, want in zip(page["runs"], rows, strict=True):
            if want["id"] == ids[0]:
                assert got["wall_seconds"] is None and want["wall_seconds"] == float("inf")
                want = {**want, "wall_seconds": None}
            if want["id"] == ids[1]:
                assert got["stats"] == {"h": None, "e": 1}
                want = {**want, "stats": {"h": None, "e": 1}}
            assert got == want
    solved = json.loads(q.list_runs_json(conn, status="solved"))["runs"]
    assert [r["stats"] for r in solved] == [{"expansions": 3}]
    flags = [r["cancel_requested"] for r in json.loads(q.list_runs_json(conn))["runs"]]
    assert flags == [False, False, False, True] and {type(f) for f in flags} == {bool}


def test_the_json_page_keeps_finished_runs_written_and_rewrites_a_changed_one(db):
    import json

    _, (_, ids) = _batch(db, n=3)
    cache = q.RunJSONCache(size=2)
    with db.write() as conn:
        q.claim_next_run(conn, worker_pid=7)
        q.finish_run(conn, ids[0], status="failed", message="first try", planner_seconds=1.0)
        q.claim_next_run(conn, worker_pid=7)  # ids[1] running: never kept
    conn = db.read()
    first = q.list_runs_json(conn, cache=cache)
    assert first == q.list_runs_json(conn) and len(cache) == 1
    # the kept text is what is served: a change the version does not see stays unseen ...
    with db.write() as w:
        w.execute("UPDATE runs SET message = 'edited' WHERE id = ?", (ids[0],))
    assert json.loads(q.list_runs_json(conn, cache=cache))["runs"][0]["message"] == "first try"
    # ... and one it sees (the run queued again and finished anew) is written again
    with db.write() as w:
        w.execute(
            "UPDATE runs SET status = 'queued', attempts = attempts + 1 WHERE id = ?", (ids[0],)
        )
    page = json.loads(q.list_runs_json(conn, cache=cache))
    assert page["runs"][0]["status"] == "queued" and page["runs"][0]["message"] == "edited"
    with db.write() as w:
        w.execute("UPDATE runs SET status = 'solved', message = 'second' WHERE id = ?", (ids[0],))
        w.execute("UPDATE runs SET status = 'failed', finished = 1.0 WHERE id != ?", (ids[0],))
    page = json.loads(q.list_runs_json(conn, cache=cache))
    assert [r["status"] for r in page["runs"]] == ["solved", "failed", "failed"]
    assert page["runs"][0]["message"] == "second" and len(cache) == 2  # bounded: size 2
    assert q.list_runs_json(conn, cache=cache) == q.list_runs_json(conn)
