"""The workbench end to end, as a new user would use it, against a real ``lazytamp serve``
process on a free port with a temporary database, in headless Chromium with every request to
another host than 127.0.0.1 aborted.

1. Generate two Random test problems, open one, launch LAZY with the default configuration,
   watch the counters move, see ``solved``; open the search tree (a skeleton node, its CG);
   open Φ (as many rows as the API has); launch a 2-configuration batch on both problems and
   see the solve-rate plot with one curve per configuration.
2. With ``LAZYTAMP_TOKEN`` set, the first write asks for the token once and then succeeds.

Each step is photographed into a folder that a failure names.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import httpx

from tests.server.conftest import free_port, server_process
from tests.web.workbench_page import WorkbenchPage, open_page


@contextlib.contextmanager
def served(tmp_path: Path, token: str | None = None, *extra: str) -> Iterator[str]:
    """``lazytamp serve`` with one worker (and a token when given); its base URL."""
    port = free_port()
    with server_process(tmp_path / "wb.db", port, "--workers", "1", *extra, token=token):
        yield f"http://127.0.0.1:{port}"


def _counter(p: WorkbenchPage, name: str) -> int:
    text = p.page.locator(f"[data-testid=run-view] b[data-testid=counter-{name}]").inner_text()
    return int(text.replace(",", "")) if text.strip().isdigit() else 0


def test_a_new_user_solves_a_problem_and_sees_why(browser, tmp_path: Path) -> None:
    shots = tmp_path / "screens"
    with served(tmp_path) as url, open_page(browser, url, shots) as p:
        api = httpx.Client(base_url=url, timeout=30)
        p.shot("open")

        # two Random test problems (seed 3: a run that lasts long enough to watch)
        p.generate("rearrangement", "random", "test", 2, 3)
        rows = p.page.locator("[data-testid=problems-table] tr[data-problem-id]")
        rows.nth(1).wait_for(timeout=30_000)
        assert rows.count() == 2, p.where()
        p.shot("generated")

        # open one and launch LAZY with the default configuration
        rows.nth(0).click()
        p.tab("run")
        p.page.locator("form[data-testid=launch-form] fieldset[data-config='0']").wait_for()
        p.page.click("[data-testid=launch-run]")
        status = p.page.locator("[data-testid=run-view] [data-testid=run-status]")
        seen: set[int] = set()
        for _ in range(600):  # up to 60 s, reading the counters as they tick
            seen.add(_counter(p, "expansions") + _counter(p, "stream-evaluations"))
            if status.inner_text().strip() == "solved":
                break
            p.page.wait_for_timeout(100)
        p.shot("run")
        assert status.inner_text().strip() == "solved", p.where()
        assert len(seen) >= 2 and max(seen) > 0, f"the counters never moved: {seen} ({p.where()})"
        assert p.page.locator("[data-testid=plan] > li").count() >= 2
        (run,) = [r["id"] for r in api.get("/runs").json()["runs"]]

        # the search tree: a skeleton node, and its computation graph
        p.tab("tree")
        p.page.locator(f"[data-testid=tree-ready][data-run='{run}']").wait_for(timeout=20_000)
        p.page.locator("[data-testid=tree-skeletons] [data-skeleton-id]").first.click()
        p.page.locator(
            "[data-node-id][data-status=skeleton], [data-node-id][data-status=refined]"
        ).first.wait_for()
        cg = p.page.locator("[data-testid=node-detail] [data-testid=node-cg]")
        cg.wait_for(timeout=20_000)
        assert cg.locator("tr").count() >= 2, p.where()
        p.shot("tree")

        # Φ: as many rows as the API
        p.tab("phi")
        table = p.page.locator(f"table[data-testid=phi-table][data-run='{run}']")
        table.wait_for(timeout=20_000)
        keys = api.get(f"/runs/{run}/feasibility").json()
        n = len(keys["rows"] if isinstance(keys, dict) else keys)
        assert n > 0 and table.locator("tbody tr").count() == n, p.where()
        p.shot("phi")

        # a batch: both problems x 2 configurations; the solve-rate plot has 2 curves
        for box in p.page.locator("input[data-select-problem]").all():
            box.check()
        p.tab("run")
        p.page.click("[data-testid=add-config]")
        p.page.select_option("fieldset[data-config='1'] [name=heuristic_costs]", "unit")
        p.page.click("[data-testid=launch-batch]")
        view = p.page.locator("[data-testid=batch-view]")
        view.locator(".badge", has_text="finished").wait_for(timeout=120_000)
        plot = view.locator("svg[data-testid=solve-rate-plot]")
        assert plot.locator("path.curve").count() == 2, p.where()
        p.shot("batch")


def test_token_mode_asks_for_the_token_once_then_succeeds(browser, tmp_path: Path) -> None:
    shots = tmp_path / "screens"
    with served(tmp_path, token="s3cret") as url, open_page(browser, url, shots) as p:
        dialog = p.page.locator("dialog[data-testid=token-dialog]")
        # the one refused write (401) is the only error Chromium may log
        p.expect_refusal(401)
        p.generate("rearrangement", "random", "test", 1, 0)
        dialog.wait_for(state="visible", timeout=10_000)
        p.shot("asked")
        p.page.fill("[data-testid=token-input]", "s3cret")
        p.page.click("[data-testid=token-ok]")
        rows = p.page.locator("[data-testid=problems-table] tr[data-problem-id]")
        rows.first.wait_for(timeout=20_000)
        # the token is kept for the tab: no second question
        p.generate("rearrangement", "random", "test", 1, 1)
        rows.nth(1).wait_for(timeout=20_000)
        assert not dialog.is_visible(), p.where()
        p.shot("written")


def test_headless_serves_the_same_page_with_a_note_for_the_3d_view(browser, tmp_path: Path) -> None:
    with served(tmp_path) as url, open_page(browser, url, tmp_path / "screens") as p:
        p.tab("view3d")
        note = p.page.locator("[data-testid=view3d-note]")
        assert "headless" in note.inner_text()
