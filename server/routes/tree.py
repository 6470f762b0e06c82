"""``/runs/{id}/tree``: a run's search tree, LAZY's one tree over action skeletons (paper,
Algorithm 1 and Section "Lazy Bi-Level Search"), as stored from the run's events.

Flat in pages or nested to a depth (``/tree``), and for browsing a large tree without ever
reading all of it: the children of one node in pages (``/tree/children``; the roots without
``parent``), the nodes where skeletons ended (``/tree/skeletons``), and one node (``/tree/nodes/{node}``) with its path of actions from the root and,
for a skeleton's node, the skeleton's computation graph (its stream instances with inputs,
outputs and CG keys) and how its refinement ended (Algorithm "Skeleton Refinement": refined,
or the action where it failed and the failing stream instance).
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Query

from lazytamp.db import queries
from lazytamp.server.deps import DB, Authorized, Limit, Offset, StoreRead
from lazytamp.server.routes.runs import run_or_404

router = APIRouter(tags=["tree"], dependencies=[Authorized])


@router.get("/runs/{run_id}/tree", dependencies=[StoreRead])
def get_tree(
    run_id: int,
    db: DB,
    limit: Limit,
    offset: Offset = 0,
    format: Annotated[
        Literal["flat", "nested"], Query(description="a page of nodes, or nested to a depth")
    ] = "flat",
    depth: Annotated[int, Query(ge=0, le=200)] = 3,
) -> dict[str, Any]:
    run_or_404(db, run_id)
    if format == "nested":
        roots = queries.nested_tree(db.read(), run_id, depth)
        return dict(queries.finite({"run": run_id, "depth": depth, "roots": roots}))
    nodes, total = queries.tree_nodes(db.read(), run_id, limit=limit, offset=offset)
    return dict(queries.finite({"run": run_id, "nodes": nodes, "total": total}))


@router.get("/runs/{run_id}/tree/children", dependencies=[StoreRead])
def get_children(
    run_id: int,
    db: DB,
    limit: Limit,
    offset: Offset = 0,
    parent: Annotated[int | None, Query(description="a node id; omitted: the roots")] = None,
) -> dict[str, Any]:
    """One page of a node's children in the order they were made, each with
    ``stored_children`` (0: a leaf of the stored tree); ``total``: all its children."""
    run_or_404(db, run_id)
    conn = db.read()
    if parent is not None and queries.tree_node(conn, run_id, parent) is None:
        raise HTTPException(404, f"run {run_id} has no node {parent}")
    nodes, total = queries.tree_children(conn, run_id, parent, limit=limit, offset=offset)
    out = {"run": run_id, "parent": parent, "offset": offset, "nodes": nodes, "total": total}
    return dict(queries.finite(out))


@router.get("/runs/{run_id}/tree/skeletons", dependencies=[StoreRead])
def get_skeletons(run_id: int, db: DB, limit: Limit, offset: Offset = 0) -> dict[str, Any]:
    """One page of the nodes where a skeleton ended (``skeleton_id`` 0, 1, ... in the order
    found), with their status: skeleton, failed (refinement failed) or refined."""
    run_or_404(db, run_id)
    nodes, total = queries.tree_skeletons(db.read(), run_id, limit=limit, offset=offset)
    return dict(queries.finite({"run": run_id, "offset": offset, "nodes": nodes, "total": total}))


@router.get("/runs/{run_id}/tree/nodes/{node_id}", dependencies=[StoreRead])
def get_node(run_id: int, node_id: int, db: DB) -> dict[str, Any]:
    """A node, its path from the root (``path``: the nodes, ``actions``: their actions), and
    for a skeleton's node ``skeleton``: its actions, CG and refinement outcome (else null)."""
    run_or_404(db, run_id)
    conn = db.read()
    node = queries.tree_node(conn, run_id, node_id)
    if node is None:
        raise HTTPException(404, f"run {run_id} has no node {node_id}")
    path = queries.tree_path(conn, run_id, node_id)
    skeleton = None
    if node["skeleton_id"] is not None:
        skeleton = skeleton_json(queries.skeleton_record(conn, run_id, int(node["skeleton_id"])))
    out = {
        "run": run_id,
        "node": node,
        "path": path,
        "actions": [p["action"] for p in path if p["action"] is not None],
        "skeleton": skeleton,
    }
    return dict(queries.finite(out))


def skeleton_json(record: queries.SkeletonRecord | None) -> dict[str, Any] | None:
    """A skeleton's record with ``failing``: the stream instance where its refinement failed."""
    if record is None:
        return None
    failing = record.failing()
    out = asdict(record)
    out["failing"] = None if failing is None else asdict(failing)
    return out
