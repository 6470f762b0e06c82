"""``/batches``: the batches of runs (problems x configurations x seeds), their progress
(counts per status, solved share, median times), their runs grouped by solver configuration
(for the fraction of problems solved within t seconds, one curve per configuration, as in the
paper's experiments) and their runs as CSV."""

from __future__ import annotations

import csv
import io
from typing import Any

from fastapi import APIRouter, HTTPException, Response

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.server.deps import DB, Limit, Offset, StoreRead

router = APIRouter(tags=["batches"])


def _known(db: Database, batch_id: int) -> None:
    if not queries.batch_exists(db.read(), batch_id):
        raise HTTPException(404, f"unknown batch id {batch_id}")


@router.get("/batches", dependencies=[StoreRead])
def get_batches(db: DB, limit: Limit, offset: Offset = 0) -> dict[str, Any]:
    """The batches, newest first, with their run counts per status."""
    rows, total = queries.list_batches(db.read(), limit=limit, offset=offset)
    return {"batches": queries.finite(rows), "total": total}


@router.get("/batches/{batch_id}", dependencies=[StoreRead])
def get_batch(batch_id: int, db: DB) -> dict[str, Any]:
    summary = queries.batch_summary(db.read(), batch_id)
    if summary is None:
        raise HTTPException(404, f"unknown batch id {batch_id}")
    return dict(queries.finite(summary))


@router.get("/batches/{batch_id}/configs", dependencies=[StoreRead])
def get_batch_configs(batch_id: int, db: DB) -> dict[str, Any]:
    """The batch's runs per solver configuration (in the request's order): counts per status
    and the solved runs' planner times, ascending."""
    _known(db, batch_id)
    configs = queries.batch_configs(db.read(), batch_id)
    return {"batch": batch_id, "configs": queries.finite(configs)}


@router.get(
    "/batches/{batch_id}/runs.csv",
    response_class=Response,
    responses={200: {"content": {"text/csv": {}}, "description": "one row per run"}},
)
def get_batch_csv(batch_id: int, db: DB) -> Response:
    """The batch's runs as CSV, one row per run (a header row first)."""
    _known(db, batch_id)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(queries.BATCH_CSV_COLUMNS)
    writer.writerows(queries.batch_run_rows(db.read(), batch_id))
    return Response(
        out.getvalue(),
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="batch-{batch_id}-runs.csv"'},
    )
