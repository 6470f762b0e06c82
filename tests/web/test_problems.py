"""The problems panel in a real browser: generate problems and see them listed with their
domain's summary, filter and page the list, upload a problem JSON file (and a refused one),
delete the selected problem."""

from __future__ import annotations

import json

import pytest

from lazytamp.domains.registry import load_document
from tests.web.workbench_page import generate, open_page, workbench_server

pytestmark = pytest.mark.slow


def _summary(doc: dict) -> dict:
    checked, plugin = load_document(doc)
    s = plugin.summarize(checked)
    return {"objects": s.objects, "goal_text": s.goal_text}


def test_generate_two_problems_and_see_their_summaries(browser, tmp_path) -> None:
    with (
        workbench_server(tmp_path) as (url, api),
        open_page(browser, url, tmp_path / "screens") as bench,
    ):
        page = bench.page
        bench.generate("rearrangement", "random", "test", 2, 7)
        bench.wait_count("[data-testid=problems-table] tr[data-problem-id]", 2)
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
            doc = api.get(f"/problems/{pid}").json()["document"]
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
        bench.listen("selection")
        page.check(f"input[data-select-problem='{bench.rows()[0]}']")
        assert bench.heard("selection") == [int(bench.rows()[0])]
        assert bench.state("selection") == [int(bench.rows()[0])]
        # a refused generate request shows the server's message next to its field
        page.locator("form[data-testid=generate-form] [name=count]").fill("0")
        bench.expect_refusal(422)
        page.click("[data-testid=generate-submit]")
        message = bench.field_error("form[data-testid=generate-form]", "count")
        assert "greater than or equal to 1" in message
        bench.shot("count refused")


def test_filter_and_page_the_list(browser, tmp_path) -> None:
    with workbench_server(tmp_path) as (url, api):
        for split, count in (("train", 22), ("test", 1)):
            generate(api, "pickplace2d", "growing", split=split, count=count)
        with open_page(browser, url, tmp_path / "screens") as bench:
            page = bench.page
            bench.wait_count("tr[data-problem-id]", 20)
            assert bench.rows()[0] == "1"
            page.click("[data-testid=page-next]")
            bench.wait_count("tr[data-problem-id]", 3)
            assert bench.rows() == ["21", "22", "23"]
            assert page.text_content("[data-testid=page-info]") == "21–23 of 23"
            page.click("[data-testid=page-prev]")
            bench.wait_count("tr[data-problem-id]", 20)
            page.select_option("[data-testid=filter-split]", "test")
            bench.wait_count("tr[data-problem-id]", 1)
            assert bench.rows() == ["23"]
            page.select_option("[data-testid=filter-domain]", "rearrangement")
            page.wait_for_selector("[data-testid=page-info]:text('no problems stored')")
            page.select_option("[data-testid=filter-domain]", "pickplace2d")
            page.select_option("[data-testid=filter-family]", "growing")
            bench.wait_count("tr[data-problem-id]", 1)
            bench.shot("filtered")


def test_upload_a_problem_file_and_delete_it(browser, tmp_path) -> None:
    with workbench_server(tmp_path) as (url, api):
        generate(api, "pickplace2d", "growing", count=1)
        doc = api.get("/problems/1").json()["document"]
        good, bad = tmp_path / "posed.json", tmp_path / "bad.json"
        good.write_text(json.dumps({**doc, "name": "uploaded"}))
        bad.write_text(json.dumps({**doc, "goal": [["on", "nothing", "red"]]}))
        with open_page(browser, url, tmp_path / "screens") as bench:
            page = bench.page
            page.wait_for_selector("tr[data-problem-id='1']")
            page.set_input_files("[data-testid=upload-input]", str(good))
            page.wait_for_selector("tr[data-problem-id='2']")
            assert page.text_content("[data-testid=upload-message]") == (
                "uploaded posed.json as problem 2"
            )
            assert api.get("/problems/2").json()["name"] == "uploaded"
            page.set_input_files("[data-testid=upload-input]", str(bad))
            bench.expect_refusal(422)
            page.wait_for_selector("[data-testid=upload-message]:text('bad.json refused')")
            assert "unknown block 'nothing'" in page.text_content("[data-testid=upload-message]")
            assert bench.rows() == ["1", "2"]
            bench.shot("uploaded")
            assert page.is_disabled("[data-testid=delete-problem]") is False  # 2 is selected
            page.click("[data-testid=delete-problem]")
            bench.wait_count("tr[data-problem-id]", 1)
            assert bench.rows() == ["1"]
            assert api.get("/problems/2").status_code == 404
            assert page.is_disabled("[data-testid=delete-problem]")
            bench.shot("deleted")
