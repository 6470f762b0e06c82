"""The workbench page in headless Chromium for the browser tests, and the server behind it.

``open_page`` opens the page in a fresh browser context where every request that is not to the
server under test (on 127.0.0.1) is aborted and reported; console errors, page errors and failed
requests are collected and none is allowed unless the test declared it (``expect_refusal``).
Screenshots go to a folder that a failure names. ``workbench_server`` starts a server (a temp
database, one worker, no token) with a REST client; the problem helpers make small problems and
a solved run.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
from playwright.sync_api import Browser, ConsoleMessage, Page, Route

from lazytamp.server.config import ServerConfig
from tests.server.conftest import live_server, wait_runs

STATE_JS = "/static/js/state.js"
READY = "body[data-ready=true]"

# ---------------------------------------------------------------- the server and its problems


def server_config(tmp_path: Path) -> ServerConfig:
    """The test server's settings: a temp database in ``tmp_path``, one worker, no token, no
    3D view (a test that wants one replaces ``headless``)."""
    return ServerConfig(db_path=tmp_path / "lazytamp.db", workers=1, token=None, headless=True)


@contextlib.contextmanager
def workbench_server(tmp_path: Path) -> Iterator[tuple[str, httpx.Client]]:
    """A live server of ``server_config(tmp_path)``: its base URL and a REST client of it."""
    with (
        live_server(server_config(tmp_path)) as url,
        httpx.Client(base_url=url, timeout=60) as client,
    ):
        yield url, client


def generate(client: httpx.Client, domain: str, family: str, **body: Any) -> list[int]:
    """Problems generated on the server (``body``: split, count, seed); their ids."""
    r = client.post("/problems/generate", json={"domain": domain, "family": family, **body})
    assert r.status_code == 201, r.text
    return [int(i) for i in r.json()["ids"]]


def small_problems(client: httpx.Client, n: int) -> list[int]:
    """``n`` small pickplace2d problems (1 and 2 blocks: they solve in well under a second)."""
    return generate(client, "pickplace2d", "growing", split="test", count=8, seed=3)[:n]


def random_problem(client: httpx.Client) -> int:
    """A rearrangement Random test problem that LAZY solves in about a second (74 expansions
    with the default configuration): long enough to watch it run."""
    (problem,) = generate(client, "rearrangement", "random", split="test", count=1, seed=3)
    return problem


def solved_run(client: httpx.Client) -> int:
    """A solved run of a small generated problem (pickplace2d)."""
    (problem,) = generate(client, "pickplace2d", "growing", split="test", count=1)
    (run,) = client.post("/runs", json={"problem": problem, "time_limit": 30}).json()["runs"]
    (done,) = wait_runs(client, [run])
    assert done["status"] == "solved", done
    return int(run)


# ---------------------------------------------------------------- the page


class WorkbenchPage:
    """An open workbench page at ``url`` and what went wrong on it."""

    def __init__(self, page: Page, url: str, screens: Path) -> None:
        self.page, self.url, self.screens = page, url, screens
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.refusals: list[int] = []
        self.steps = 0
        page.on("request", lambda r: self.requests.append(r.url))
        page.on("console", self._console)
        page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        page.on("requestfailed", lambda r: self.errors.append(f"failed: {r.url} {r.failure}"))

    def _console(self, message: ConsoleMessage) -> None:
        if message.type == "error":
            self.errors.append(f"console: {message.text}")

    def route(self, route: Route) -> None:
        """Only the server under test is reachable: any other request is aborted, and noted."""
        if not route.request.url.startswith(self.url + "/"):
            self.errors.append(f"request to another host: {route.request.url}")
            route.abort()
        else:
            route.continue_()

    def expect_refusal(self, status: int) -> None:
        """The next request is meant to be refused with ``status`` (Chromium logs each refused
        request as a console error): that one log line is not a problem."""
        self.refusals.append(status)

    def unexpected(self) -> list[str]:
        """The errors seen, less one console line per refusal the test declared."""
        out = []
        refusals = list(self.refusals)
        for e in self.errors:
            status = next((s for s in refusals if f"status of {s} " in e), None)
            if e.startswith("console: Failed to load resource") and status is not None:
                refusals.remove(status)
            else:
                out.append(e)
        return out

    def where(self) -> str:
        return f"screenshots in {self.screens}"

    def shot(self, step: str) -> Path:
        """A full-page screenshot, numbered in the order taken."""
        self.steps += 1
        self.screens.mkdir(parents=True, exist_ok=True)
        path = self.screens / f"{self.steps:02d}-{step}.png"
        self.page.screenshot(path=str(path), full_page=True)
        return path

    # the page's state bus (state.js)

    def emit(self, topic: str, value: Any) -> None:
        """``emit(topic, value)`` of the page's own state module, as a panel would."""
        self.page.evaluate(
            "([src, topic, value]) => import(src).then((m) => m.emit(topic, value))",
            [STATE_JS, topic, value],
        )

    def listen(self, topic: str) -> None:
        """Keep the last value published on ``topic`` (read it with ``heard``)."""
        self.page.evaluate(
            "([src, topic]) => import(src).then((m) => m.on(topic, (v) => {"
            " (window.__heard ??= {})[topic] = v; }))",
            [STATE_JS, topic],
        )

    def heard(self, topic: str) -> Any:
        return self.page.evaluate("(topic) => (window.__heard ?? {})[topic]", topic)

    def state(self, key: str) -> Any:
        """``state[key]`` of the page's state module."""
        return self.page.evaluate(
            "([src, key]) => import(src).then((m) => m.state[key])", [STATE_JS, key]
        )

    # the panels

    def tab(self, name: str) -> None:
        self.page.click(f"[data-tab={name}]")

    def wait_count(self, selector: str, n: int) -> None:
        """Wait until exactly ``n`` elements match ``selector``."""
        self.page.wait_for_function(
            "([sel, n]) => document.querySelectorAll(sel).length === n", arg=[selector, n]
        )

    def generate(self, domain: str, family: str, split: str, count: int, seed: int) -> None:
        """Fill the problems panel's generate form and submit it."""
        form = self.page.locator("form[data-testid=generate-form]")
        form.locator("[name=domain]").select_option(domain)
        form.locator("[name=family]").select_option(family)
        form.locator("[name=split]").select_option(split)
        form.locator("[name=count]").fill(str(count))
        form.locator("[name=seed]").fill(str(seed))
        self.page.click("[data-testid=generate-submit]")

    def rows(self) -> list[str]:
        """The ids of the problems listed, in order."""
        return self.page.eval_on_selector_all(
            "[data-testid=problems-table] tr[data-problem-id]",
            "rows => rows.map(r => r.dataset.problemId)",
        )

    def field_error(self, form: str, path: str) -> str:
        """The message about ``path`` that ``form`` shows right after its ``data-field=path``
        element (waits for it); its text."""
        error = self.page.locator(f"{form} .field-error[data-error-for='{path}']")
        error.wait_for()
        after = self.page.evaluate(
            "([form, path]) => document.querySelector(`${form} [data-field='${path}']`)"
            ".nextElementSibling.dataset.errorFor",
            [form, path],
        )
        assert after == path, f"the message about {path} is not next to its field"
        return error.text_content() or ""


LOOPBACK = "http://127.0.0.1"


def loopback_only(route: Route) -> None:
    """A route handler that lets a page reach loopback only: the server and the 3D view's
    frame (served on a port of its own); every other request is aborted."""
    if route.request.url.startswith(LOOPBACK):
        route.continue_()
    else:
        route.abort()


@contextlib.contextmanager
def open_page(browser: Browser, url: str, screens: Path) -> Iterator[WorkbenchPage]:
    """The workbench at ``url`` once it is usable, in a fresh context. On a failure the page is
    photographed into ``screens`` and the assertion names the folder; when the test is done, no
    error may have been seen but those it declared."""
    context = browser.new_context(viewport={"width": 1400, "height": 900}, accept_downloads=True)
    p = WorkbenchPage(context.new_page(), url, screens)
    context.route("**/*", p.route)
    try:
        try:
            p.page.goto(url + "/")
            p.page.wait_for_selector(READY, timeout=20_000)
            yield p
            unexpected = p.unexpected()
            assert unexpected == [], f"errors on the page: {unexpected}"
        except BaseException as exc:
            with contextlib.suppress(Exception):
                p.shot("failure")
            if isinstance(exc, Exception):
                raise AssertionError(f"{exc}\n({p.where()})") from exc
            raise
    finally:
        context.close()
