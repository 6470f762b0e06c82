"""The Runs & batches tab in a real browser: a batch of 2 configurations on 2 problems, launched
from the Run tab, gets its counts per configuration, the solve-rate plot with one curve per
configuration, and a CSV download with one row per run; the runs list opens a run."""

from __future__ import annotations

import csv
import io
import re

from tests.web.workbench_page import open_page, small_problems, workbench_server


def test_a_two_config_batch_plots_two_curves_and_downloads_its_csv(browser, tmp_path):
    with (
        workbench_server(tmp_path) as (url, client),
        open_page(browser, url, tmp_path / "screens") as p,
    ):
        problems = small_problems(client, 2)
        p.tab("run")
        p.page.locator("fieldset[data-config='0']").wait_for()
        p.emit("selection", problems)
        p.page.click("[data-testid=add-config]")
        p.page.select_option("fieldset[data-config='1'] [name=heuristic]", "goalcount")
        p.page.fill("[name=time_limit]", "20")
        p.page.click("[data-testid=launch-batch]")
        # the page switches to the batch; it refreshes until every run is done
        view = p.page.locator("[data-testid=batch-view]")
        view.locator(".badge", has_text="finished").wait_for(timeout=60000)
        p.shot("batch")
        (batch,) = client.get("/batches").json()["batches"]
        assert batch["size"] == 4 and batch["configs"] == 2
        runs = client.get("/runs", params={"batch": batch["id"]}).json()["runs"]
        assert [r["config"]["heuristic"] for r in runs] == ["hadd", "goalcount"] * 2

        plot = view.locator("svg[data-testid=solve-rate-plot]")
        curves = plot.locator("path.curve")
        assert curves.count() == 2
        assert [curves.nth(i).get_attribute("data-config") for i in range(2)] == ["0", "1"]
        configs = client.get(f"/batches/{batch['id']}/configs").json()["configs"]
        for i, config in enumerate(configs):
            # a step up (a "V" segment) per solved run; the counts in the table
            d = curves.nth(i).get_attribute("d") or ""
            assert len(re.findall(r"V", d)) == len(config["solved_seconds"]), d
            row = view.locator(f"[data-testid=batch-configs] tr[data-config='{i}']")
            solved = row.locator("[data-testid=config-solved]").inner_text()
            assert solved == str(config["counts"]["solved"])
            assert row.locator("[data-testid=config-failed]").inner_text() == str(
                config["counts"]["failed"]
            )
        assert sum(c["counts"]["solved"] for c in configs) >= 1
        assert plot.locator(".legend").count() == 2
        assert plot.locator("text.tick").count() >= 6  # both axes have ticks
        assert plot.locator("text.label").count() == 2

        with p.page.expect_download() as info:
            view.locator("a[data-testid=csv-download]").click()
        path = info.value.path()
        rows = list(csv.DictReader(io.StringIO(open(path).read())))
        assert sorted(int(r["run"]) for r in rows) == sorted(r["id"] for r in runs)
        assert {r["status"] for r in rows} <= {"solved", "failed"}

        # the runs list: the batch's 4 runs; a click opens one in the Run tab
        table = p.page.locator("table[data-testid=runs-table]")
        assert table.locator("tr[data-run-id]").count() == 4
        first = runs[0]["id"]
        table.locator(f"tr[data-run-id='{first}']").click()
        expected = client.get(f"/runs/{first}").json()["status"]
        p.page.locator("[data-testid=run-status]").filter(has_text=expected).wait_for()
        assert p.page.locator("[data-panel=run]").is_visible()
        assert f"Run #{first}" in p.page.inner_text("[data-testid=run-view] h2")
