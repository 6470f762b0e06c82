"""The browser workbench: its page at ``/`` (static files of ``lazytamp.web``, plain ES modules
with no build step) and ``GET /workbench/config``, what the page needs to know of this server
(headless or not, and where its 3D view is)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse

from lazytamp.server.deps import Config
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
