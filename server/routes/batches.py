"""``GET /batches/{id}``: a batch's progress (counts per status, solved share, median times)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException

from lazytamp.db import queries
from lazytamp.server.deps import DB

router = APIRouter(tags=["batches"])


@router.get("/batches/{batch_id}")
def get_batch(batch_id: int, db: DB) -> dict[str, Any]:
    summary = queries.batch_summary(db.read(), batch_id)
    if summary is None:
        raise HTTPException(404, f"unknown batch id {batch_id}")
    return dict(queries.finite(summary))
