"""/docs, /redoc and the workbench page work offline: they load only packaged assets, in a real
browser too."""

from __future__ import annotations

import re
from urllib.parse import urljoin, urlparse

import httpx
from fastapi import FastAPI
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient

from lazytamp.server.app import ROUTERS
from lazytamp.server.routes import docs
from tests.server.conftest import live_server

URL = re.compile(r"""(?:https?:)?//[^\s"'<>)]+""")
PAGES = ("/docs", "/redoc", "/docs/oauth2-redirect")


def _outside_urls(html: str) -> list[str]:
    """Absolute URLs in ``html`` whose host is not 127.0.0.1."""
    return [
        u
        for u in URL.findall(html)
        if urlparse(u if ":" in u else "http:" + u).hostname not in ("127.0.0.1", None)
    ]


def _assets(html: str) -> list[str]:
    return re.findall(r"""(?:src|href)=["']([^"']+)["']""", html)


def test_pages_reference_only_packaged_assets() -> None:
    app = FastAPI(docs_url=None, redoc_url=None)
    app.include_router(docs.router)
    docs.mount_static(app)
    client = TestClient(app)
    for page in PAGES:
        r = client.get(page)
        assert r.status_code == 200, page
        assert _outside_urls(r.text) == [], page
        for asset in _assets(r.text):
            assert asset.startswith("/static/vendor/"), (page, asset)
            got = client.get(asset)
            assert got.status_code == 200 and len(got.content) > 0, asset


def _get_routes_without_parameters() -> list[str]:
    """The GET routes of every router the app includes that take no path parameter."""
    return sorted(
        route.path
        for module in ROUTERS
        for route in module.router.routes
        if isinstance(route, APIRoute) and "GET" in route.methods and "{" not in route.path
    )


def test_the_server_serves_no_page_that_loads_from_outside(make_config) -> None:
    """Every page of the real app (each GET route without path parameters that answers HTML,
    so pages added later are checked too): no reference to a host other than 127.0.0.1."""
    pages = []
    with live_server(make_config()) as base:
        for path in _get_routes_without_parameters():
            if path.endswith("/events"):  # an event stream never ends
                continue
            r = httpx.get(base + path, timeout=30)
            if "text/html" in r.headers.get("content-type", ""):
                pages.append(path)
                assert _outside_urls(r.text) == [], path
    assert set(PAGES) <= set(pages), pages


def test_docs_redoc_and_the_workbench_render_with_the_internet_cut_off(
    browser, make_config
) -> None:
    """Real Chromium, every request to another host than 127.0.0.1 aborted: Swagger UI shows
    a known operation, ReDoc renders it, the workbench page becomes usable, and no request
    failed or left the machine."""
    with live_server(make_config()) as base:
        page = browser.new_page()
        outside: list[str] = []
        failed: list[str] = []

        def only_loopback(route) -> None:
            if urlparse(route.request.url).hostname == "127.0.0.1":
                route.continue_()
            else:
                outside.append(route.request.url)
                route.abort()

        page.route("**/*", only_loopback)
        page.on("requestfailed", lambda req: failed.append(f"{req.url}: {req.failure}"))
        try:
            page.goto(urljoin(base, "/docs"))
            page.wait_for_selector(
                '.opblock-summary-path[data-path="/problems/generate"]', timeout=30_000
            )
            page.goto(urljoin(base, "/redoc"))
            page.get_by_text("/problems/generate", exact=True).first.wait_for(timeout=30_000)
            assert page.locator("redoc, [class*=redoc-wrap]").count() > 0
            page.goto(urljoin(base, "/"))  # the workbench page
            page.wait_for_function("document.body.dataset.ready === 'true'", timeout=30_000)
            page.locator("[data-testid=problems-table]").wait_for(timeout=30_000)
        finally:
            page.close()
        assert outside == [], f"requests to other hosts: {outside}"
        assert failed == [], f"failed requests: {failed}"
