"""``GET /runs/{id}/events``: a run's planner events as Server-Sent Events (server/sse.py):
the stored ones from ``since`` (or after ``Last-Event-ID`` on a reconnect), then live ones,
then an ``end`` event with the run's final status."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Query, Request
from fastapi.responses import StreamingResponse

from lazytamp.db import queries
from lazytamp.server.deps import DB, Hub
from lazytamp.server.sse import event_stream

router = APIRouter(tags=["events"])


@router.get("/runs/{run_id}/events")
async def get_events(
    request: Request,
    run_id: int,
    db: DB,
    hub: Hub,
    since: Annotated[int, Query(ge=0, description="first sequence number to replay")] = 0,
    last_event_id: Annotated[str | None, Header()] = None,
) -> StreamingResponse:
    if queries.run_status(db.read(), run_id) is None:
        raise HTTPException(404, f"unknown run id {run_id}")
    if last_event_id is not None and last_event_id.strip().isdigit():
        since = max(since, int(last_event_id) + 1)
    stream = event_stream(db, hub, run_id, since, disconnected=request.is_disconnected)
    return StreamingResponse(
        stream,
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )
