"""The feasibility database Φ (paper, Section "Incorporating Feedback") as stored: the
attempts and successes per CG key of one run, or aggregated over the runs on one scene, each
with its estimate φ (``lazytamp.planner.lazy.feasibility.phi_of_counts``) and the stream of
its stream instance (read from the key by ``lazytamp.planner.lazy.cg.stream_of_key``).  A warm
run's ``rows`` include the scene's Φ it started from; ``own`` is what the run itself added."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from lazytamp.db import queries
from lazytamp.planner.lazy.cg import stream_of_key
from lazytamp.planner.lazy.feasibility import phi_of_counts
from lazytamp.server.deps import DB, StoreRead
from lazytamp.server.routes.runs import run_or_404

router = APIRouter(tags=["feasibility"])


def phi_json(rows: list[tuple[str, int, int]]) -> list[dict[str, Any]]:
    return [
        {
            "key": k,
            "stream": stream_of_key(k),
            "attempts": a,
            "successes": s,
            "phi": phi_of_counts(a, s),
        }
        for k, a, s in rows
    ]


@router.get("/runs/{run_id}/feasibility", dependencies=[StoreRead])
def get_run_feasibility(run_id: int, db: DB) -> dict[str, Any]:
    """The run's Φ; ``scene``: the key of its problem's scene (``/scenes/{scene}/feasibility``)."""
    run_or_404(db, run_id)
    conn = db.read()
    rows = queries.phi_run_rows(conn, run_id)
    scene = queries.run_scene_key(conn, run_id)
    own = queries.phi_run_deltas(conn, run_id)
    return {
        "run": run_id,
        "scene": scene,
        "rows": phi_json(rows),
        "total": len(rows),
        "own": phi_json(own),
    }


@router.get("/scenes/{scene_key}/feasibility", dependencies=[StoreRead])
def get_scene_feasibility(scene_key: str, db: DB) -> dict[str, Any]:
    rows = queries.phi_scene_rows(db.read(), scene_key)
    return {"scene": scene_key, "rows": phi_json(rows), "total": len(rows)}
