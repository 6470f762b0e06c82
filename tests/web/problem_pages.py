"""The workbench page in a real browser, for the problems panel's and the editor's tests: every
request to another host than 127.0.0.1 aborted, failed requests and console errors collected
(none is allowed), a screenshot of each step kept in a folder the failure message names.

A panel module this build does not have yet (a 404 under /static/js/) is answered by a stub
whose ``mount`` does nothing, so the panels here are tested on their own."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlparse

from playwright.sync_api import Browser, Page

from lazytamp.server.config import ServerConfig
from tests.server.conftest import live_server

STUB = "export function mount() {}\n"


class Workbench:
    """An open workbench page and what it saw go wrong."""

    def __init__(self, page: Page, screens: Path) -> None:
        self.page = page
        self.screens = screens
        self.problems: list[str] = []
        self.refusals: list[int] = []
        self.steps = 0

    def expect_refusal(self, status: int) -> None:
        """The next request is meant to be refused with ``status`` (Chromium logs each refused
        request as a console error): that one log line is not a problem."""
        self.refusals.append(status)

    def unexpected(self) -> list[str]:
        out = []
        for p in self.problems:
            status = next((s for s in self.refusals if f"status of {s} " in p), None)
            if p.startswith("console: Failed to load resource") and status is not None:
                self.refusals.remove(status)
            else:
                out.append(p)
        return out

    def shot(self, step: str) -> Path:
        self.steps += 1
        path = self.screens / f"{self.steps:02d}-{step}.png"
        self.page.screenshot(path=str(path), full_page=True)
        return path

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

    def rows(self) -> list[str]:
        """The ids of the problems listed, in order."""
        return self.page.eval_on_selector_all(
            "[data-testid=problems-table] tr[data-problem-id]",
            "rows => rows.map(r => r.dataset.problemId)",
        )


@contextlib.contextmanager
def workbench(browser: Browser, base: str, screens: Path) -> Iterator[Workbench]:
    """The page at ``base`` once it is usable; on a failure a screenshot in ``screens``."""
    screens.mkdir(parents=True, exist_ok=True)
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    bench = Workbench(page, screens)

    def only_loopback(route) -> None:
        url = urlparse(route.request.url)
        if url.hostname == "127.0.0.1" and url.path.startswith("/static/js/"):
            response = route.fetch()
            if response.status == 404:
                route.fulfill(status=200, content_type="text/javascript", body=STUB)
            else:
                route.fulfill(response=response)
        elif url.hostname == "127.0.0.1":
            route.continue_()
        else:
            bench.problems.append(f"request to another host: {route.request.url}")
            route.abort()

    page.route("**/*", only_loopback)
    page.on("requestfailed", lambda r: bench.problems.append(f"failed: {r.url} {r.failure}"))
    page.on(
        "console",
        lambda m: bench.problems.append(f"console: {m.text}") if m.type == "error" else None,
    )
    page.on("pageerror", lambda e: bench.problems.append(f"page error: {e}"))
    try:
        page.goto(base + "/")
        page.wait_for_selector("body[data-ready=true]", timeout=15_000)
        yield bench
    except Exception as exc:
        with contextlib.suppress(Exception):
            bench.shot("failure")
        raise AssertionError(f"{exc}\n(screenshots in {screens})") from exc
    finally:
        page.close()
    unexpected = bench.unexpected()
    assert unexpected == [], f"{unexpected} (screenshots in {screens})"


@contextlib.contextmanager
def served(
    browser: Browser, config: ServerConfig, screens: Path
) -> Iterator[tuple[str, Workbench]]:
    """A live server of ``config`` and its workbench page: (base URL, page)."""
    with live_server(config) as base, workbench(browser, base, screens) as bench:
        yield base, bench
