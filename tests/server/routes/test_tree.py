"""GET /runs/{id}/tree (flat, nested), /tree/children (a node's children in pages, the roots
without a parent) and /tree/nodes/{node} (its path from the root; a skeleton's CG and how its
refinement ended), on trees stored from planner events."""

from __future__ import annotations

import pytest

from lazytamp.db import queries
from lazytamp.server.routes import tree

from .conftest import add_problem, add_runs


@pytest.fixture
def client(make_client):
    return make_client(tree, max_page=50)


def expanded(node_id, parent_id, depth, action=None, **kw):
    return {
        "kind": "node_expanded",
        "node_id": node_id,
        "parent_id": parent_id,
        "depth": depth,
        "action": action,
        **kw,
    }


def store(db, events):
    _, (run,) = add_runs(db, add_problem(db))
    with db.write() as conn:
        queries.insert_events(conn, run, 0, events)
    return run


def test_tree_flat_and_nested(client, db):
    run = store(
        db,
        [
            expanded(0, None, 0, priority=1.0),
            expanded(1, 0, 1, "a"),
            expanded(2, 1, 2, "b"),
        ],
    )
    flat = client.get(f"/runs/{run}/tree", params={"limit": 2}).json()
    assert flat["total"] == 3 and [n["node_id"] for n in flat["nodes"]] == [0, 1]
    nested = client.get(f"/runs/{run}/tree", params={"format": "nested", "depth": 1}).json()
    (root,) = nested["roots"]
    assert root["children_nodes"][0]["node_id"] == 1 and root["children_nodes"][0]["truncated"]
    assert client.get(f"/runs/{run}/tree", params={"format": "xml"}).status_code == 422
    assert client.get("/runs/999/tree").status_code == 404


def test_children_in_pages_with_their_stored_counts(client, db):
    # a root with 7 children; child 3 has 2 children of its own
    events = [expanded(0, None, 0, children=7)]
    events += [expanded(i, 0, 1, f"(a{i})", priority=float(i)) for i in range(1, 8)]
    events += [expanded(8, 3, 2, "(b8)"), expanded(9, 3, 2, "(b9)")]
    run = store(db, events)
    roots = client.get(f"/runs/{run}/tree/children").json()
    assert roots["total"] == 1 and roots["parent"] is None
    (root,) = roots["nodes"]
    assert root["node_id"] == 0 and root["stored_children"] == 7 and root["children"] == 7

    seen = []
    for offset in (0, 3, 6):
        page = client.get(
            f"/runs/{run}/tree/children", params={"parent": 0, "limit": 3, "offset": offset}
        ).json()
        assert page["total"] == 7 and page["offset"] == offset
        seen += [(n["node_id"], n["stored_children"]) for n in page["nodes"]]
    assert seen == [(1, 0), (2, 0), (3, 2), (4, 0), (5, 0), (6, 0), (7, 0)]
    kids = client.get(f"/runs/{run}/tree/children", params={"parent": 3}).json()
    assert [n["action"] for n in kids["nodes"]] == ["(b8)", "(b9)"]
    assert client.get(f"/runs/{run}/tree/children", params={"parent": 8}).json()["total"] == 0

    assert client.get(f"/runs/{run}/tree/children", params={"parent": 99}).status_code == 404
    assert client.get("/runs/999/tree/children").status_code == 404
    r = client.get(f"/runs/{run}/tree/children", params={"limit": 51})
    assert r.status_code == 422 and "limit" in r.json()["detail"]


CG = [
    {"stream": "grasp", "inputs": ["b1"], "outputs": ["#o0"], "key": "grasp(b1)"},
    {"stream": "ik", "inputs": ["b1", "#o0"], "outputs": ["#o1"], "key": "ik(b1,grasp(b1)[0])"},
    {"stream": "pose", "inputs": ["b1", "t"], "outputs": ["#o2"], "key": "pose(b1,t)"},
]


def evaluated(sid, inst, ok):
    return {
        "kind": "stream_evaluated",
        "skeleton_id": sid,
        "stream": inst["stream"],
        "cg_key": inst["key"],
        "inputs": [[0.5, 1.0]],
        "outputs": [[1.0]] if ok else None,
        "error": None if ok else "no sample",
    }


def skeleton_events():
    """Root 0 -> 1 (pick) -> 2 (place); skeleton 0 ends at node 3 under 1 (never expanded, as
    the search returns a goal node unexpanded) and fails at action 1; skeleton 1 (node 4, under
    2) is refined; skeleton 2 (node 5) has no outcome stored yet."""
    g, ik, pose = CG
    return [
        expanded(0, None, 0),
        expanded(1, 0, 1, "(pick b1)"),
        expanded(2, 1, 2, "(place b1)"),
        {"kind": "skeleton_found", "skeleton_id": 0, "node_id": 3, "actions": ["(pick b1)", "(move)"], "cg": CG},
        {"kind": "refinement_started", "skeleton_id": 0},
        evaluated(0, g, True),
        evaluated(0, ik, False),  # action 0 fails at first ...
        evaluated(0, g, True),
        evaluated(0, ik, True),
        evaluated(0, pose, False),  # ... then action 1 is the dead end
        evaluated(0, pose, False),
        {"kind": "refinement_failed", "skeleton_id": 0, "action_index": 1, "action": "(move)"},
        {"kind": "skeleton_found", "skeleton_id": 1, "node_id": 4, "actions": ["(pick b1)", "(place b1)", "(go)"], "cg": CG[:1]},
        evaluated(1, g, True),
        {"kind": "solved", "skeleton_id": 1, "actions": ["(pick b1)", "(place b1)", "(go)"]},
        {"kind": "skeleton_found", "skeleton_id": 2, "node_id": 5, "actions": ["(nowhere)", "(x)"], "cg": []},
    ]  # fmt: skip


def test_a_skeleton_node_has_its_path_cg_and_where_refinement_failed(client, db):
    run = store(db, skeleton_events())
    d = client.get(f"/runs/{run}/tree/nodes/3").json()
    assert d["node"]["status"] == "failed" and d["node"]["parent_id"] == 1
    assert [p["node_id"] for p in d["path"]] == [0, 1, 3]
    assert d["actions"] == ["(pick b1)", "(move)"]
    sk = d["skeleton"]
    assert sk["skeleton_id"] == 0 and sk["cg"] == CG and sk["outcome"] == "failed"
    assert sk["action_index"] == 1 and sk["action"] == "(move)" and sk["evaluations"] == 6
    assert sk["failing"] == {
        "stream": "pose",
        "cg_key": "pose(b1,t)",
        "count": 2,
        "error": "no sample",
    }
    assert {f["cg_key"]: f["count"] for f in sk["failures"]} == {CG[1]["key"]: 1, CG[2]["key"]: 2}
    # the skeleton's node is listed among its parent's children
    kids = client.get(f"/runs/{run}/tree/children", params={"parent": 1}).json()["nodes"]
    assert {n["node_id"]: n["status"] for n in kids} == {2: "expanded", 3: "failed"}


def test_refined_pending_and_plain_nodes(client, db):
    run = store(db, skeleton_events())
    refined = client.get(f"/runs/{run}/tree/nodes/4").json()
    assert refined["node"]["status"] == "refined"
    assert [p["node_id"] for p in refined["path"]] == [0, 1, 2, 4]
    assert refined["skeleton"]["outcome"] == "refined" and refined["skeleton"]["failing"] is None
    assert refined["skeleton"]["evaluations"] == 1
    # skeleton 2's parent path is not stored: its node is a root; no outcome yet
    pending = client.get(f"/runs/{run}/tree/nodes/5").json()
    assert pending["node"]["parent_id"] is None and pending["skeleton"]["outcome"] == "pending"
    roots = client.get(f"/runs/{run}/tree/children").json()["nodes"]
    assert [n["node_id"] for n in roots] == [0, 5]
    plain = client.get(f"/runs/{run}/tree/nodes/2").json()
    assert plain["skeleton"] is None and plain["actions"] == ["(pick b1)", "(place b1)"]
    root = client.get(f"/runs/{run}/tree/nodes/0").json()
    assert root["actions"] == [] and [p["node_id"] for p in root["path"]] == [0]
    assert client.get(f"/runs/{run}/tree/nodes/77").status_code == 404


def test_skeletons_in_the_order_found(client, db):
    run = store(db, skeleton_events())
    page = client.get(f"/runs/{run}/tree/skeletons", params={"limit": 2}).json()
    assert page["total"] == 3
    assert [(n["skeleton_id"], n["node_id"], n["status"]) for n in page["nodes"]] == [
        (0, 3, "failed"),
        (1, 4, "refined"),
    ]
    rest = client.get(f"/runs/{run}/tree/skeletons", params={"offset": 2}).json()["nodes"]
    assert [(n["skeleton_id"], n["status"]) for n in rest] == [(2, "skeleton")]
    assert client.get("/runs/999/tree/skeletons").status_code == 404
