"""The Φ panel in a real browser: as many rows as the API returns (run and scene scope),
sorted by a clicked header (again: reversed), filtered by text, and the CG keys of a selected
refinement failure highlighted and scrolled into view."""

from __future__ import annotations

import random

from bench.workbench import store_synthetic_run
from lazytamp.db import Database, queries
from lazytamp.planner.lazy.cg import instance_key, output_key
from tests.web.workbench_page import open_page, server_config, solved_run, workbench_server

ROWS = "[data-testid=phi-table] tbody tr"


def show_phi(p, run: int, count: int) -> None:
    p.emit("tab", "phi")
    p.emit("run", run)
    p.page.wait_for_selector(f'[data-testid=phi-table][data-run="{run}"][data-scope=run]')
    p.wait_count(ROWS, count)


def column(p, index: int) -> list[str]:
    return p.page.locator(f"{ROWS} td:nth-child({index})").all_inner_texts()


def test_a_solved_runs_phi_has_the_apis_rows_in_both_scopes(browser, tmp_path):
    with workbench_server(tmp_path) as (url, api):
        run = solved_run(api)
        own = api.get(f"/runs/{run}/feasibility").json()
        scene = api.get(f"/scenes/{own['scene']}/feasibility").json()
        assert own["total"] > 0
        with open_page(browser, url, tmp_path / "screens") as p:
            show_phi(p, run, own["total"])
            keys = p.page.locator(ROWS).evaluate_all("rows => rows.map(r => r.dataset.key)")
            assert sorted(keys) == sorted(r["key"] for r in own["rows"]), p.where()
            streams = dict(zip(keys, column(p, 2), strict=True))
            assert streams == {r["key"]: r["stream"] for r in own["rows"]}
            p.page.select_option("[data-testid=phi-scope]", "scene")
            p.page.wait_for_selector("[data-testid=phi-table][data-scope=scene]")
            p.page.wait_for_function(
                "([sel, n]) => document.querySelectorAll(sel).length === n",
                arg=[ROWS, scene["total"]],
            )
            p.shot("phi")


def synthetic_phi(db_path, n: int = 300) -> tuple[int, list[tuple[str, int, int]]]:
    """A stored run with ``n`` more Φ rows over four streams, nested keys among them."""
    run = store_synthetic_run(db_path, 10)
    rng = random.Random(3)
    rows = []
    for i in range(n):
        grasp = instance_key("sample-grasp", [f"b{i}"])
        key = [
            grasp,
            instance_key("ik", [f"b{i}", "p1", output_key(grasp, 0)]),
            instance_key("sample-pose", [f"b{i}", "table"]),
            instance_key("test-cfree", [f"b{i}", f"b{i + 1}"]),
        ][i % 4]
        attempts = rng.randrange(1, 40)
        rows.append((key, attempts, rng.randrange(0, attempts + 1)))
    db = Database(db_path)
    with db.write() as conn:
        queries.upsert_phi_run(conn, run, rows)
        stored = queries.phi_run_rows(conn, run)  # with the synthetic run's own
    db.close()
    return run, stored


def numbers(texts: list[str]) -> list[float]:
    return [float(t) for t in texts]


def test_phi_sorts_filters_and_highlights_a_failure(browser, tmp_path):
    run, rows = synthetic_phi(server_config(tmp_path).db_path)
    with (
        workbench_server(tmp_path) as (url, api),
        open_page(browser, url, tmp_path / "screens") as p,
    ):
        show_phi(p, run, len(rows))
        # sort: a numeric column first descending, then ascending
        p.page.click("th[data-sort=attempts]")
        attempts = numbers(column(p, 3))
        assert attempts == sorted(attempts, reverse=True)
        assert attempts[0] == max(a for _, a, _ in rows)
        p.page.click("th[data-sort=attempts]")
        assert numbers(column(p, 3)) == sorted(attempts)
        p.page.click("th[data-sort=phi]")
        phis = numbers(column(p, 5))
        assert phis == sorted(phis, reverse=True), p.where()
        p.page.click("th[data-sort=stream]")
        streams = column(p, 2)
        assert streams == sorted(streams)
        p.page.click("th[data-sort=key]")
        by_key = column(p, 1)
        p.page.click("th[data-sort=key]")
        assert column(p, 1) == by_key[::-1]

        # filter: the rows whose key or stream contains the text
        p.page.fill("[data-testid=phi-filter]", "ik(")
        expected = sorted(k for k, _, _ in rows if "ik(" in k)
        p.wait_count(ROWS, len(expected))
        assert sorted(column(p, 1)) == expected
        p.page.fill("[data-testid=phi-filter]", "")
        p.wait_count(ROWS, len(rows))

        # a refinement failure selected elsewhere: its keys highlighted, the first in view
        failing = [by_key[2], by_key[39]]  # far down the table as sorted now (key, descending)
        p.emit("failure", {"run": run, "cg_keys": failing})
        lit = p.page.locator(f"{ROWS}.highlight")
        lit.first.wait_for()
        assert sorted(lit.evaluate_all("rs => rs.map(r => r.dataset.key)")) == sorted(failing)
        in_view = p.page.evaluate(
            """(sel) => { const r = document.querySelector(sel).getBoundingClientRect();
                return r.top >= 0 && r.bottom <= window.innerHeight; }""",
            f"{ROWS}.highlight",
        )
        assert in_view, p.where()
        p.shot("highlight")
