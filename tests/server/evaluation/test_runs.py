"""One run of an evaluation (``execute``) and the results table a rerun resumes from."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from lazytamp.domains.registry import get_domain
from lazytamp.server.evaluation.runs import COLUMNS, Ledger, RunRow, RunTask, execute, pending
from lazytamp.server.models import SolverConfig


def _task(tmp_path: Path, config: dict, time_limit: float = 10.0) -> RunTask:
    doc = get_domain("pickplace2d").generate("growing", "test", 1, 0)[0]
    path = tmp_path / "problem.json"
    path.write_text(doc.model_dump_json())
    solver = SolverConfig.model_validate(config)
    return RunTask(
        "growing",
        doc.name,
        1,
        "c",
        solver.model_dump_json(),
        0,
        time_limit,
        str(path),
        str(tmp_path / "plan.json"),
    )


def test_execute_solves_validates_and_writes_the_plan(tmp_path):
    row = execute(_task(tmp_path, {}))
    assert row.status == "solved" and row.validated is True
    assert 0 < row.planner_seconds <= row.wall_seconds and row.expansions >= 1
    assert row.skeletons >= 1 and row.stream_evaluations >= 1
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["plan"], "the solution document lists the plan's actions"


def test_a_configuration_that_cannot_run_is_an_error_row(tmp_path):
    missing = tmp_path / "missing.pt"
    config = {"priority": "levints", "policy": "gat", "model": str(missing)}
    row = execute(_task(tmp_path, config))
    assert row.status == "error" and not row.solved and row.validated is None
    assert "no such model file" in row.message and str(missing) in row.message
    task = replace(_task(tmp_path, {}), document=str(tmp_path / "gone.json"))
    row = execute(task)
    assert row.status == "error" and "gone.json" in row.message


def _row(problem: str, seed: int, **kw) -> RunRow:
    values = dict(
        family="f",
        problem=problem,
        size=3,
        config="c",
        seed=seed,
        status="solved",
        planner_seconds=1.25,
        expansions=4,
        skeletons=2,
        stream_evaluations=9,
        validated=True,
        time_limit=5.0,
        message='a "quoted", message\nwith a newline',
        wall_seconds=1.5,
        finished="2026-01-01T00:00:00.000+00:00",
    )
    values.update(kw)
    return RunRow(**values)


def test_ledger_round_trip_skips_a_cut_line_and_appends_after_it(tmp_path):
    path = tmp_path / "results.csv"
    ledger = Ledger(path)
    assert ledger.rows == {} and path.read_text().strip() == ",".join(COLUMNS)
    a, b = _row("p1", 0), _row("p2", 1, status="deadline", validated=None)
    ledger.append(a)
    ledger.append(b)
    assert Ledger(path).rows == {a.key: a, b.key: b}
    path.write_text(path.read_text() + "f,p3,3,c,0,sol")  # killed while writing a row
    reopened = Ledger(path)
    assert reopened.rows == {a.key: a, b.key: b}
    c = _row("p3", 0)
    reopened.append(c)
    assert Ledger(path).rows == {a.key: a, b.key: b, c.key: c}
    rows = reopened.finish()
    assert [r.problem for r in rows] == ["p1", "p2", "p3"]
    data = json.loads(path.with_suffix(".json").read_text())
    assert [d["solved"] for d in data] == [True, False, True]
    assert data[1]["validated"] is None and data[0]["message"] == a.message


def test_pending_leaves_out_the_runs_with_a_row(tmp_path):
    task = _task(tmp_path, {})
    other = replace(task, seed=1)
    done = {task.key: _row(task.problem, 0, family="growing")}
    assert list(pending([task, other], done)) == [other]
