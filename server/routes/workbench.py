"""The browser workbench: its page at ``/`` (static files of ``lazytamp.web``, plain ES modules
with no build step), ``GET /workbench/config``, what the page needs to know of this server
(headless or not, and where its 3D view is), ``GET /workbench/edits``, the problems the 3D
view's posing stored since the page last asked (the page reloads them in its editor),
``GET /runs/{id}/recording``, a run's 3D view as one HTML file that plays offline, and
``GET /view/metrics``, what the 3D view measured of itself on a server started with
``--view-metrics``."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, HTMLResponse

from lazytamp.server.bounds import INT64_MAX
from lazytamp.server.deps import DB, Config
from lazytamp.server.openapi import refusals
from lazytamp.web import assets

router = APIRouter(tags=["workbench"])


@router.get("/", include_in_schema=False)
def page() -> FileResponse:
    return FileResponse(assets.STATIC_DIR / "index.html", media_type="text/html")


@router.get("/workbench/config")
def workbench_config(request: Request, config: Config) -> dict[str, Any]:
    """``headless``: the server was started with ``--headless`` (no 3D view);
    ``viser_port``: the port of the 3D view, or null when there is none."""
    return {"headless": config.headless, "viser_port": viser_port(request)}


def viser_port(request: Request) -> int | None:
    """The port the running 3D view listens on (None: headless, or not started)."""
    view = getattr(request.app.state, "view", None)
    return None if view is None else int(view.port)


@router.get("/workbench/edits")
def view_edits(
    request: Request, since: Annotated[int, Query(ge=0, le=INT64_MAX)] = 0
) -> dict[str, Any]:
    """The 3D view's stored drags numbered above ``since``, oldest first: each names the
    ``problem`` edited and the problem ``saved`` that holds the edit (``problem`` itself, or a
    new one when ``problem`` has runs); ``seq``: the number of the latest (ask with it next;
    after a restart of the server it starts again from 0)."""
    view = getattr(request.app.state, "view", None)
    if view is None:
        return {"seq": 0, "edits": []}
    edits, seq = view.edits.read(since)
    return {
        "seq": seq,
        "edits": [{"seq": e.seq, "problem": e.problem, "saved": e.saved} for e in edits],
    }


@router.get(
    "/view/metrics",
    responses=refusals(404, s404="the server was not started with --view-metrics"),
)
def view_metrics(
    request: Request,
    since: Annotated[int, Query(ge=0, le=INT64_MAX)] = 0,
    ticks_since: Annotated[int, Query(ge=0, le=INT64_MAX)] = 0,
) -> dict[str, Any]:
    """The 3D view's measurements (``lazytamp.web.view.metrics``): flushes, events drawn,
    latencies (s, event creation to the end of the flush that drew it) from index ``since``,
    durations of the ticks that drew from index ``ticks_since``, CPU seconds of its threads,
    the runs its tabs follow; 404 unless the server was started with ``--view-metrics`` (and
    not ``--headless``)."""
    view = getattr(request.app.state, "view", None)
    snapshot = None if view is None else view.metrics_snapshot(since, ticks_since)
    if snapshot is None:
        raise HTTPException(
            404, "the 3D view is not measured: start the server with --view-metrics"
        )
    return dict(snapshot)


@router.get(
    "/runs/{run_id}/recording",
    response_class=HTMLResponse,
    responses=refusals(409, s409="a headless server, or a run of a domain that draws nothing"),
)
def run_recording(
    run_id: Annotated[int, PathParam(ge=0, le=INT64_MAX)], db: DB, config: Config
) -> HTMLResponse:
    """The run's 3D view (its scene and, with the live view, its events replayed at the
    run's pace) as one self-contained HTML file that plays offline; 409 on a headless
    server (no 3D view) or for a domain that draws nothing."""
    if config.headless:
        raise HTTPException(409, "this server runs headless (--headless): it has no 3D view")
    from lazytamp.web.view.recording import NotRecordable, record_run
    from lazytamp.web.view.server import DatabaseSource

    try:
        html = record_run(DatabaseSource(db), run_id)
    except NotRecordable as exc:
        raise HTTPException(409, f"run {run_id} cannot be recorded: {exc}") from exc
    if html is None:
        raise HTTPException(404, f"unknown run id {run_id}")
    disposition = f'attachment; filename="run-{run_id}.html"'
    return HTMLResponse(html, headers={"Content-Disposition": disposition})
