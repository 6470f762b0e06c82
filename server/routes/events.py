"""``GET /runs/{id}/events``: a run's planner events as Server-Sent Events (server/sse.py):
the stored ones from ``since`` (or after ``Last-Event-ID`` on a reconnect), then live ones,
then an ``end`` event with the run's final status.

``Last-Event-ID`` is what the server sent as ``id:``, an event's sequence number: ASCII digits
below 2^63 - 1.  An empty one is ignored (a browser sends none before the first event); any
other value is a 422 naming the header, as is a ``since`` beyond 2^63 - 1: a client that
cannot resume gets an error it can read, never a stream that breaks.  The server keeps at most
``max_event_streams`` streams open at once; one more is a 503.
"""

from __future__ import annotations

import re
from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Query, Request
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from lazytamp.db import queries
from lazytamp.server.bounds import INT64_MAX
from lazytamp.server.deps import DB, Config, Hub
from lazytamp.server.errors import BadInput
from lazytamp.server.openapi import refusals
from lazytamp.server.sse import event_stream

router = APIRouter(tags=["events"])

_SEQ = re.compile(r"[0-9]{1,19}")


def resume_after(last_event_id: str | None) -> int | None:
    """The sequence number in a ``Last-Event-ID`` header (None: none given); 422 naming the
    header when it is not one."""
    if last_event_id is None or not last_event_id.strip():
        return None
    text = last_event_id.strip()
    if _SEQ.fullmatch(text) is None or int(text) >= INT64_MAX:
        raise BadInput(
            f"Last-Event-ID: {text[:40]!r} is not an event id (a sequence number,"
            f" 0 <= id < {INT64_MAX})"
        )
    return int(text)


@router.get(
    "/runs/{run_id}/events",
    response_class=StreamingResponse,
    responses={
        200: {"content": {"text/event-stream": {}}, "description": "the run's events"},
        **refusals(503, s503="too many event streams open"),
    },
)
async def get_events(
    request: Request,
    run_id: int,
    db: DB,
    hub: Hub,
    config: Config,
    since: Annotated[
        int, Query(ge=0, le=INT64_MAX, description="first sequence number to replay")
    ] = 0,
    last_event_id: Annotated[
        str | None,
        Header(
            description="the last event id received (a reconnect resumes after it)",
            json_schema_extra={"pattern": "^[0-9]{0,19}$"},
        ),
    ] = None,
) -> StreamingResponse:
    resumed = resume_after(last_event_id)
    if resumed is not None:
        since = max(since, resumed + 1)
    if await run_in_threadpool(lambda: queries.run_status(db.read(), run_id)) is None:
        raise HTTPException(404, f"unknown run id {run_id}")
    if hub.subscriber_count() >= config.max_event_streams:
        raise HTTPException(
            503, f"too many event streams open ({config.max_event_streams}); try again later"
        )
    stream = event_stream(db, hub, run_id, since, disconnected=request.is_disconnected)
    return StreamingResponse(
        stream,
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )
