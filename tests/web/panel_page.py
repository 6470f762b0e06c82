"""The workbench page in a headless browser for the panel tests: only 127.0.0.1 reachable,
console errors and failed requests collected, screenshots on failure, the page's state bus."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx

from lazytamp.server.config import ServerConfig
from tests.server.conftest import wait_runs

STATE_JS = "/static/js/state.js"


def server_config(tmp_path: Path, **kw: Any) -> ServerConfig:
    """A live server's settings: a temp database, one worker, no token (as ``make_config``)."""
    kw.setdefault("db_path", tmp_path / "lazytamp.db")
    kw.setdefault("workers", 1)
    kw.setdefault("token", None)
    kw.setdefault("headless", True)  # no 3D view unless a test asks for one
    return ServerConfig(**kw)


def solved_run(url: str) -> int:
    """A solved run of a small generated problem (pickplace2d) on the server at ``url``."""
    with httpx.Client(base_url=url, timeout=60) as c:
        r = c.post(
            "/problems/generate",
            json={"domain": "pickplace2d", "family": "growing", "split": "test", "count": 1},
        )
        (problem,) = r.json()["ids"]
        (run,) = c.post("/runs", json={"problem": problem, "time_limit": 30}).json()["runs"]
        (done,) = wait_runs(c, [run])
        assert done["status"] == "solved", done
        return run


class PanelPage:
    """A page of the workbench at ``url`` and what went wrong on it."""

    def __init__(self, page: Any, url: str, shots: Path) -> None:
        self.page, self.url, self.shots = page, url, shots
        self.errors: list[str] = []
        self.requests: list[str] = []
        page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        page.on("requestfailed", lambda r: self.errors.append(f"request failed: {r.url}"))
        page.on("request", lambda r: self.requests.append(r.url))

    def open(self) -> None:
        self.page.goto(self.url + "/")
        self.page.wait_for_function("document.body.dataset.ready === 'true'", timeout=20000)

    def emit(self, topic: str, value: Any) -> None:
        """``emit(topic, value)`` of the page's own state module."""
        self.page.evaluate(
            "([src, topic, value]) => import(src).then((m) => m.emit(topic, value))",
            [STATE_JS, topic, value],
        )

    def shot(self, name: str) -> None:
        self.shots.mkdir(parents=True, exist_ok=True)
        self.page.screenshot(path=str(self.shots / f"{name}.png"), full_page=True)

    def where(self) -> str:
        return f"screenshots in {self.shots}"


@contextlib.contextmanager
def panel_page(browser: Any, url: str, shots: Path) -> Iterator[PanelPage]:
    """A fresh context whose requests not to ``url`` are aborted; on an exception the page is
    photographed into ``shots``; afterwards no console error and no failed request."""
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    context.route(
        "**/*",
        lambda route: route.continue_() if route.request.url.startswith(url) else route.abort(),
    )
    p = PanelPage(context.new_page(), url, shots)
    try:
        try:
            yield p
        except BaseException:
            with contextlib.suppress(Exception):
                p.shot("failure")
            raise
        assert not p.errors, f"errors on the page: {p.errors} ({p.where()})"
    finally:
        context.close()
