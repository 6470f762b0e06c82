"""Helpers of the Run and Runs & batches browser tests: a live server with one worker, small
problems, and a page that may reach only 127.0.0.1 and must log no console error."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from lazytamp.server.config import ServerConfig
from lazytamp.web.assets import STATIC_DIR
from tests.server.conftest import live_server

# panels of the page other than these tests' own: where a module is absent from this build,
# the page loads an empty panel in its place (the tests look only at the Run and Runs tabs)
OTHER_PANELS = ("problems", "editor", "tree", "phi", "view3d")
EMPTY_PANEL = "export function mount() {}\n"


@contextlib.contextmanager
def workbench(tmp_path: Path) -> Iterator[tuple[str, httpx.Client]]:
    """A live server (one worker process, a temp database) and a REST client of it."""
    config = ServerConfig(db_path=tmp_path / "workbench.db", workers=1, token=None, headless=True)
    with live_server(config) as url, httpx.Client(base_url=url, timeout=30) as client:
        yield url, client


def small_problems(client: httpx.Client, n: int) -> list[int]:
    """``n`` small pickplace2d problems (1 and 2 blocks: they solve in well under a second)."""
    r = client.post(
        "/problems/generate",
        json={"domain": "pickplace2d", "family": "growing", "split": "test", "count": 8, "seed": 3},
    )
    assert r.status_code == 201, r.text
    return list(r.json()["ids"][:n])


def random_problem(client: httpx.Client) -> int:
    """A rearrangement Random test problem that LAZY solves in about a second (74 expansions
    with the default configuration): long enough to watch it run."""
    r = client.post(
        "/problems/generate",
        json={
            "domain": "rearrangement",
            "family": "random",
            "split": "test",
            "count": 1,
            "seed": 3,
        },
    )
    assert r.status_code == 201, r.text
    return int(r.json()["ids"][0])


@dataclass
class Page:
    """A page of the workbench and what went wrong on it."""

    page: Any
    screens: Path
    problems: list[str] = field(default_factory=list)
    expected: list[str] = field(default_factory=list)

    def expect_console(self, text: str) -> None:
        """A console error containing ``text`` is expected (Chromium logs every 4xx response)."""
        self.expected.append(text)

    def emit(self, topic: str, value: Any) -> None:
        """Publish on the page's bus, as the problems panel does when a problem is picked."""
        self.page.evaluate(
            "([t, v]) => import('/static/js/state.js').then((m) => m.emit(t, v))", [topic, value]
        )

    def tab(self, name: str) -> None:
        self.page.click(f"[data-tab={name}]")

    def shot(self, name: str) -> Path:
        self.screens.mkdir(parents=True, exist_ok=True)
        path = self.screens / f"{name}.png"
        self.page.screenshot(path=str(path), full_page=True)
        return path

    def check_clean(self) -> None:
        problems = [p for p in self.problems if not any(e in p for e in self.expected)]
        assert not problems, problems


@contextlib.contextmanager
def open_page(browser: Any, url: str, screens: Path) -> Iterator[Page]:
    """The workbench at ``url``, ready; on failure a screenshot lands in ``screens`` and the
    assertion names the folder."""
    context = browser.new_context(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
    page = context.new_page()
    out = Page(page, screens)

    def route(r: Any) -> None:
        if not r.request.url.startswith(url):
            out.problems.append(f"request outside the server: {r.request.url}")
            r.abort()
            return
        name = r.request.url[len(url) :].split("?")[0]
        module = name.removeprefix("/static/js/").removesuffix(".js")
        if (
            name.startswith("/static/js/")
            and module in OTHER_PANELS
            and not (STATIC_DIR / "js" / f"{module}.js").exists()
        ):
            r.fulfill(status=200, content_type="text/javascript", body=EMPTY_PANEL)
            return
        r.continue_()

    page.route("**/*", route)
    page.on("console", lambda m: m.type == "error" and out.problems.append(f"console: {m.text}"))
    page.on("pageerror", lambda e: out.problems.append(f"page error: {e}"))
    page.on(
        "requestfailed",
        lambda r: out.problems.append(f"request failed: {r.url} {r.failure}"),
    )
    try:
        page.goto(url + "/")
        page.wait_for_selector("body[data-ready=true]", timeout=15000)
        yield out
        out.check_clean()
    except BaseException as exc:
        with contextlib.suppress(Exception):
            out.shot("failure")
        raise AssertionError(f"{exc} (screenshots in {screens})") from exc
    finally:
        context.close()
