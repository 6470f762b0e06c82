"""The problems panel in a real browser: generate problems and see them listed with their
domain's summary, filter and page the list, upload a problem JSON file (and a refused one),
delete the selected problem."""

from __future__ import annotations

import json

import httpx
import pytest

from lazytamp.domains.registry import load_document
from tests.server.conftest import live_server, make_config
from tests.web.problem_pages import served, workbench

__all__ = ["make_config"]

pytestmark = pytest.mark.slow


def _summary(doc: dict) -> dict:
    checked, plugin = load_document(doc)
    s = plugin.summarize(checked)
    return {"objects": s.objects, "goal_text": s.goal_text}


def test_generate_two_problems_and_see_their_summaries(browser, make_config, tmp_path) -> None:
    with served(browser, make_config(workers=1), tmp_path / "screens") as (base, bench):
        page = bench.page
        form = page.locator("form[data-testid=generate-form]")
        form.locator("[name=domain]").select_option("rearrangement")
        form.locator("[name=family]").select_option("random")
        form.locator("[name=split]").select_option("test")
        form.locator("[name=count]").fill("2")
        form.locator("[name=seed]").fill("7")
        page.click("[data-testid=generate-submit]")
        page.wait_for_function(
            "document.querySelectorAll('[data-testid=problems-table] tr[data-problem-id]')"
            ".length === 2"
        )
        bench.shot("generated")
        head = page.eval_on_selector_all(
            "[data-testid=problems-table] thead th", "t => t.map(x => x.textContent)"
        )
        assert head == [
            "",
            "id",
            "domain",
            "family",
            "split",
            "seed",
            "blocks",
            "blockers",
            "",
            "goal",
        ]
        for pid in bench.rows():
            doc = httpx.get(f"{base}/problems/{pid}").json()["document"]
            want = _summary(doc)
            row = page.locator(f"tr[data-problem-id='{pid}']")
            cells = row.locator("td").all_text_contents()
            assert cells[1:6] == [pid, "rearrangement", "random", "test", str(doc["seed"])]
            assert cells[6:8] == [str(want["objects"]["blocks"]), str(want["objects"]["blockers"])]
            goal = page.text_content(f"tr[data-goal-of='{pid}'] td[data-column=goal]")
            assert goal == want["goal_text"] and " on " in goal
        assert sorted(int(r) - int(bench.rows()[0]) for r in bench.rows()) == [0, 1]
        # a click selects the problem, a checkbox adds it to the selection
        page.click(f"tr[data-problem-id='{bench.rows()[1]}'] td:nth-child(3)")
        page.wait_for_selector(f"tr.selected[data-problem-id='{bench.rows()[1]}']")
        page.evaluate(
            "import('/static/js/state.js')"
            ".then(m => m.on('selection', v => { window.selectedProblems = v; }))"
        )
        page.check(f"input[data-select-problem='{bench.rows()[0]}']")
        assert page.evaluate("window.selectedProblems") == [int(bench.rows()[0])]
        selected = page.evaluate("import('/static/js/state.js').then(m => m.state.selection)")
        assert selected == [int(bench.rows()[0])]
        # a refused generate request shows the server's message next to its field
        form.locator("[name=count]").fill("0")
        bench.expect_refusal(422)
        page.click("[data-testid=generate-submit]")
        message = bench.field_error("form[data-testid=generate-form]", "count")
        assert "greater than or equal to 1" in message
        bench.shot("count refused")


def test_filter_and_page_the_list(browser, make_config, tmp_path) -> None:
    with live_server(make_config(workers=1)) as base:
        for family, split, count in (("growing", "train", 22), ("growing", "test", 1)):
            body = {"domain": "pickplace2d", "family": family, "split": split, "count": count}
            assert httpx.post(f"{base}/problems/generate", json=body).status_code == 201
        with workbench(browser, base, tmp_path / "screens") as bench:
            page = bench.page
            page.wait_for_function("document.querySelectorAll('tr[data-problem-id]').length === 20")
            assert bench.rows()[0] == "1"
            page.click("[data-testid=page-next]")
            page.wait_for_function("document.querySelectorAll('tr[data-problem-id]').length === 3")
            assert bench.rows() == ["21", "22", "23"]
            assert page.text_content("[data-testid=page-info]") == "21–23 of 23"
            page.click("[data-testid=page-prev]")
            page.wait_for_function("document.querySelectorAll('tr[data-problem-id]').length === 20")
            page.select_option("[data-testid=filter-split]", "test")
            page.wait_for_function("document.querySelectorAll('tr[data-problem-id]').length === 1")
            assert bench.rows() == ["23"]
            page.select_option("[data-testid=filter-domain]", "rearrangement")
            page.wait_for_selector("[data-testid=page-info]:text('no problems stored')")
            page.select_option("[data-testid=filter-domain]", "pickplace2d")
            page.select_option("[data-testid=filter-family]", "growing")
            page.wait_for_function("document.querySelectorAll('tr[data-problem-id]').length === 1")
            bench.shot("filtered")


def test_upload_a_problem_file_and_delete_it(browser, make_config, tmp_path) -> None:
    with live_server(make_config(workers=1)) as base:
        body = {"domain": "pickplace2d", "family": "growing", "count": 1}
        httpx.post(f"{base}/problems/generate", json=body)
        doc = httpx.get(f"{base}/problems/1").json()["document"]
        good, bad = tmp_path / "posed.json", tmp_path / "bad.json"
        good.write_text(json.dumps({**doc, "name": "uploaded"}))
        bad.write_text(json.dumps({**doc, "goal": [["on", "nothing", "red"]]}))
        with workbench(browser, base, tmp_path / "screens") as bench:
            page = bench.page
            page.wait_for_selector("tr[data-problem-id='1']")
            page.set_input_files("[data-testid=upload-input]", str(good))
            page.wait_for_selector("tr[data-problem-id='2']")
            assert page.text_content("[data-testid=upload-message]") == (
                "uploaded posed.json as problem 2"
            )
            assert httpx.get(f"{base}/problems/2").json()["name"] == "uploaded"
            page.set_input_files("[data-testid=upload-input]", str(bad))
            bench.expect_refusal(422)
            page.wait_for_selector("[data-testid=upload-message]:text('bad.json refused')")
            assert "unknown block 'nothing'" in page.text_content("[data-testid=upload-message]")
            assert bench.rows() == ["1", "2"]
            bench.shot("uploaded")
            assert page.is_disabled("[data-testid=delete-problem]") is False  # 2 is selected
            page.click("[data-testid=delete-problem]")
            page.wait_for_function("document.querySelectorAll('tr[data-problem-id]').length === 1")
            assert bench.rows() == ["1"]
            assert httpx.get(f"{base}/problems/2").status_code == 404
            assert page.is_disabled("[data-testid=delete-problem]")
            bench.shot("deleted")
