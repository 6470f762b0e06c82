"""The API's documentation pages, ``/docs`` (Swagger UI) and ``/redoc`` (ReDoc), and the
packaged static files they load (``/static``).

FastAPI's built-in pages load their bundles, fonts and favicon from public CDNs, so on a
machine without internet they are blank; these pages load only the copies vendored in the
package (``lazytamp.web.assets``).  Swagger UI's validator badge, which sends the schema to
an outside validator, is off.
"""

from __future__ import annotations

from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from lazytamp.web import assets

router = APIRouter(include_in_schema=False)

OAUTH2_REDIRECT = "/docs/oauth2-redirect"


def _openapi_url(request: Request) -> str:
    return request.app.openapi_url or "/openapi.json"


@router.get("/docs")
def swagger_ui(request: Request) -> HTMLResponse:
    return get_swagger_ui_html(
        openapi_url=_openapi_url(request),
        title=f"{request.app.title} - API",
        swagger_js_url=assets.swagger_js(),
        swagger_css_url=assets.swagger_css(),
        swagger_favicon_url=assets.favicon(),
        oauth2_redirect_url=OAUTH2_REDIRECT,
        swagger_ui_parameters={"validatorUrl": None},
    )


@router.get(OAUTH2_REDIRECT)
def swagger_ui_redirect() -> HTMLResponse:
    return get_swagger_ui_oauth2_redirect_html()


@router.get("/redoc")
def redoc(request: Request) -> HTMLResponse:
    return get_redoc_html(
        openapi_url=_openapi_url(request),
        title=f"{request.app.title} - API reference",
        redoc_js_url=assets.redoc_js(),
        redoc_favicon_url=assets.favicon(),
        with_google_fonts=False,
    )


def mount_static(app: FastAPI) -> None:
    """Serve the packaged static files at ``assets.STATIC_URL``."""
    app.mount(assets.STATIC_URL, StaticFiles(directory=assets.STATIC_DIR), name="static")
