"""``GET /health``: the server answers, its version, database and schema version, the
scheduler's state.  With a token set (``LAZYTAMP_TOKEN``), a request without it gets only
the status and the version: the database's path, the worker pids and the 3D view's port
(``viser_port``, null when headless) are for its holders.

It answers on the event loop, never in the thread pool: a health check must not queue behind
the requests that read the store (``Scheduler.status`` takes no lock)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request

from lazytamp.db.schema import SCHEMA_VERSION
from lazytamp.server.deps import Config, Queue, Trusted
from lazytamp.server.routes.workbench import viser_port

router = APIRouter(tags=["health"])


@router.get("/health")
async def health(
    request: Request, config: Config, scheduler: Queue, trusted: Trusted
) -> dict[str, Any]:
    public = {"status": "ok", "version": request.app.version}
    if not trusted:
        return public
    return {
        **public,
        "db": str(config.db_path),
        "schema_version": SCHEMA_VERSION,
        "scheduler": scheduler.status(),
        "viser_port": viser_port(request),
    }
