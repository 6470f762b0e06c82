"""``GET /health``: the server answers, its database and schema version, the scheduler's state."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from lazytamp.db.schema import SCHEMA_VERSION
from lazytamp.server.deps import Config, Queue

router = APIRouter(tags=["health"])


@router.get("/health")
def health(config: Config, scheduler: Queue) -> dict[str, Any]:
    return {
        "status": "ok",
        "db": str(config.db_path),
        "schema_version": SCHEMA_VERSION,
        "scheduler": scheduler.status(),
    }
