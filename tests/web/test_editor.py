"""The problem editor in a real browser: pose a new problem from the domain's schema (add
blocks, put them on a table and on each other, set the goal), save it as a new problem and see
it listed; then a block off every table, and the server's message next to that block's pose."""

from __future__ import annotations

import pytest

from lazytamp.domains.registry import domain_names, get_domain
from tests.web.workbench_page import generate, open_page, workbench_server

pytestmark = pytest.mark.slow

POSE = "[data-field='scene.blocks[{i}].pose']"


def settle(page) -> None:
    """Wait until the editor's requests (place, supports, open, save) have all come back."""
    page.wait_for_selector("form[data-testid=editor-form][data-pending='0']", state="attached")


def _pose(page, i: int) -> list[float]:
    return page.eval_on_selector_all(
        f"{POSE.format(i=i)} input", "xs => xs.map(x => Number(x.value))"
    )


def test_pose_save_and_refuse_a_block_off_every_table(browser, tmp_path) -> None:
    with (
        workbench_server(tmp_path) as (url, api),
        open_page(browser, url, tmp_path / "screens") as bench,
    ):
        page = bench.page
        page.select_option("[data-testid=editor-domain]", "rearrangement")
        page.click("[data-testid=editor-new]")
        page.fill("[data-field=name]", "posed tower")
        # two blocks and a blocker: each is placed on the first table when added
        for _ in range(3):
            page.click("[data-add='scene.blocks']")
            settle(page)
        page.wait_for_selector(POSE.format(i=2))
        page.select_option("[data-field='scene.blocks[2].kind']", "blocker")
        page.select_option("[data-field='scene.blocks[2].home']", "green")
        page.select_option("[data-field='scene.blocks[1].table']", "green")
        settle(page)
        page.select_option("[data-field='scene.blocks[0].table']", "blue")
        settle(page)
        page.select_option("[data-field='scene.blocks[2].table']", "b2")
        settle(page)
        b2, x = _pose(page, 1), _pose(page, 2)
        assert x[:2] == b2[:2] and x[2] > b2[2]  # the blocker stands on b2
        page.fill(f"{POSE.format(i=0)} input[title=yaw]", "0.5")
        # the goal: b1 on b2 (a block on a block), b2 on red (on a table), b3 at home on green
        for _ in range(3):
            page.click("[data-add=goal]")
        for i, (top, below) in enumerate((("b1", "b2"), ("b2", "red"), ("b3", "green"))):
            page.select_option(f"[data-field='goal[{i}][1]']", top)
            page.select_option(f"[data-field='goal[{i}][2]']", below)
        bench.shot("posed")
        page.click("[data-testid=editor-save]")
        page.wait_for_selector("[data-testid=editor-message]:text('saved as problem 1')")
        page.wait_for_selector("tr[data-problem-id='1']")
        stored = api.get("/problems/1").json()
        assert stored["name"] == "posed tower"
        assert stored["document"]["goal"] == [
            ["on", "b1", "b2"],
            ["on", "b2", "red"],
            ["on", "b3", "green"],
        ]
        blocks = stored["document"]["scene"]["blocks"]
        assert [b["kind"] for b in blocks] == ["block", "block", "blocker"]
        assert blocks[2]["home"] == "green"
        assert blocks[0]["pose"][3] == 0.5
        cells = page.locator("tr[data-problem-id='1'] td").all_text_contents()
        assert cells[6:8] == ["2", "1"]
        assert page.text_content("tr[data-goal-of='1'] td.goal") == (
            "b1 on b2, b2 on red, b3 at home (green)"
        )
        bench.shot("saved")

        # a block off every table: the server's message appears next to that block's pose
        page.fill(f"{POSE.format(i=1)} input[title=x]", "5")
        bench.expect_refusal(422)
        page.click("[data-testid=editor-save]")
        message = bench.field_error("form[data-testid=editor-form]", "scene.blocks[1].pose")
        assert "a block must rest on a table or a block" in message
        assert page.text_content("[data-testid=editor-message]") == (
            "not saved: see the marked fields"
        )
        assert api.get("/problems").json()["total"] == 1
        bench.shot("refused")


def test_edit_a_stored_problem_and_remove_objects(browser, tmp_path) -> None:
    with workbench_server(tmp_path) as (url, api):
        assert generate(api, "rearrangement", "sorting", split="train", count=1) == [1]
        doc = api.get("/problems/1").json()["document"]
        with open_page(browser, url, tmp_path / "screens") as bench:
            page = bench.page
            page.click("tr[data-problem-id='1'] td:nth-child(2)")
            page.wait_for_selector(POSE.format(i=len(doc["scene"]["blocks"]) - 1))
            names = page.eval_on_selector_all(
                "[data-field^='scene.blocks['][data-field$='].name']", "xs => xs.map(x => x.value)"
            )
            assert names == [b["name"] for b in doc["scene"]["blocks"]]
            assert page.locator("[data-field^='goal['].fact").count() == len(doc["goal"])
            # each block's table choice shows what it rests on
            rests = get_domain("rearrangement").supports(doc["scene"])
            page.wait_for_function(
                "document.querySelector(\"[data-field='scene.blocks[0].table']\").value !== ''"
            )
            shown = page.eval_on_selector_all(
                "select[data-support-of]", "xs => xs.map(x => [x.dataset.supportOf, x.value])"
            )
            assert dict(shown) == rests and set(rests.values()) == {"blue", "purple"}
            # remove the last object and the goal fact that names it, save as a new problem
            last = len(doc["scene"]["blocks"]) - 1
            page.click(f"[data-remove='scene.blocks[{last}]']")
            page.wait_for_selector(POSE.format(i=last), state="detached")
            gone = doc["scene"]["blocks"][last]["name"]
            k = next(i for i, f in enumerate(doc["goal"]) if f[1] == gone)
            page.click(f"[data-field='goal[{k}]'] button")
            page.click("[data-testid=editor-save]")
            page.wait_for_selector("tr[data-problem-id='2']")
            saved = api.get("/problems/2").json()["document"]
            assert saved["scene"]["blocks"] == doc["scene"]["blocks"][:last]
            assert saved["goal"] == [f for f in doc["goal"] if f[1] != gone]
            assert saved["family"] is None  # a posed problem is not a draw of the family
            bench.shot("edited")


def test_every_domain_round_trips_through_the_editor(browser, tmp_path) -> None:
    """A stored problem of each installed domain, opened in the form generated from its schema
    and saved unchanged as a new problem: the server accepts the same document."""
    with workbench_server(tmp_path) as (url, api):
        stored = {}
        for name in domain_names():
            family = get_domain(name).families[0]
            (pid,) = generate(api, name, family, split="train", count=1)
            stored[pid] = api.get(f"/problems/{pid}").json()["document"]
        with open_page(browser, url, tmp_path / "screens") as bench:
            page = bench.page
            for pid, doc in stored.items():
                page.click(f"tr[data-problem-id='{pid}'] td:nth-child(2)")
                page.wait_for_selector(f"h2:text('Problem {pid} ({doc['domain']})')")
                settle(page)
                page.click("[data-testid=editor-save]")
                page.wait_for_selector("[data-testid=editor-message]:text('saved as problem')")
                new = int(page.text_content("[data-testid=editor-message]").split()[-1])
                page.wait_for_selector(f"h2:text('Problem {new} ')")
                saved = api.get(f"/problems/{new}").json()["document"]
                assert (saved["scene"], saved["goal"]) == (doc["scene"], doc["goal"]), doc["domain"]
                bench.shot(doc["domain"])
