"""The command line refuses bad input with a message naming the file or the field, before it
spends time: a binary file given to ``validate``, a plan made for another problem, a
non-finite ``--time-limit``, a device or pipe as a PDDL file, an unwritable ``--json`` path
and a non-finite number in a problem document."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lazytamp.server.cli import main
from tests.planner.hand_domains import ROADS_DOMAIN, ROADS_PROBLEM

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "pickplace2d.json"
BINARY = bytes(range(256)) * 4  # not UTF-8 from byte 0x80 on


@pytest.fixture
def pddl(tmp_path: Path) -> tuple[str, str]:
    dom, prob = tmp_path / "d.pddl", tmp_path / "p.pddl"
    dom.write_text(ROADS_DOMAIN)
    prob.write_text(ROADS_PROBLEM)
    return str(dom), str(prob)


def _rearrangement_problems() -> list[dict]:
    from lazytamp.domains.registry import get_domain

    docs = get_domain("rearrangement").generate("random", "test", 2, 0)
    return [d.model_dump(mode="json") for d in docs]


@pytest.mark.parametrize("which", ["problem", "plan"])
def test_validate_names_a_binary_file(tmp_path: Path, capsys, which: str) -> None:
    prob, plan = tmp_path / "problem.json", tmp_path / "plan.json"
    prob.write_text(EXAMPLE.read_text())
    plan.write_text(json.dumps({"plan": []}))
    target = prob if which == "problem" else plan
    target.write_bytes(BINARY)
    assert main(["validate", str(prob), str(plan)]) == 2
    err = capsys.readouterr().err
    assert f"{target}: not a JSON text file" in err and "offset 128" in err, err


def test_validate_refuses_a_plan_for_another_problem(tmp_path: Path, capsys) -> None:
    first, second = _rearrangement_problems()
    assert first["name"] != second["name"]
    prob, plan = tmp_path / "problem.json", tmp_path / "plan.json"
    prob.write_text(json.dumps(first))
    plan.write_text(
        json.dumps({"domain": "rearrangement", "problem": second["name"], "actions": []})
    )
    assert main(["validate", str(prob), str(plan)]) == 2
    captured = capsys.readouterr()
    assert f"this plan is for {second['name']!r}, not {first['name']!r}" in captured.err
    assert "invalid" not in captured.out
    # the same plan named for this problem is replayed (and fails on its goal)
    plan.write_text(
        json.dumps({"domain": "rearrangement", "problem": first["name"], "actions": []})
    )
    assert main(["validate", str(prob), str(plan)]) == 1
    # a plan of another domain is refused as such too
    plan.write_text(json.dumps({"domain": "pickplace2d", "plan": []}))
    assert main(["validate", str(prob), str(plan)]) == 2
    assert "this plan is for 'pickplace2d', not 'rearrangement'" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "0", "-1"])
def test_plan_refuses_a_time_limit_that_is_not_a_positive_finite_number(
    pddl, capsys, value: str
) -> None:
    assert main(["plan", *pddl, f"--time-limit={value}"]) == 2
    err = capsys.readouterr().err
    assert f"--time-limit must be a positive finite number of seconds, got {float(value)}" in err


@pytest.mark.parametrize("value", ["nan", "inf"])
def test_solve_refuses_a_non_finite_time_limit(capsys, value: str) -> None:
    assert main(["solve", str(EXAMPLE), "--time-limit", value]) == 2
    assert "--time-limit must be a positive finite number" in capsys.readouterr().err


def test_plan_reads_a_device_and_names_what_is_wrong_in_it(pddl, tmp_path: Path, capsys) -> None:
    dom, prob = pddl
    assert main(["plan", "/dev/null", prob]) == 2
    err = capsys.readouterr().err
    assert "no such file" not in err and "/dev/null:1:1: unexpected end of file" in err, err
    assert main(["plan", dom, str(tmp_path)]) == 2
    assert f"{tmp_path}: is a directory" in capsys.readouterr().err
    assert main(["plan", dom, str(tmp_path / "missing.pddl")]) == 2
    assert "no such file" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["plan", "solve"])
def test_an_unwritable_json_path_is_refused_before_planning(
    pddl, tmp_path: Path, capsys, command: str
) -> None:
    inputs = list(pddl) if command == "plan" else [str(EXAMPLE)]
    for out, why in (
        (tmp_path / "nowhere" / "x.json", "no such directory"),
        (tmp_path, "is a directory"),
    ):
        assert main([command, *inputs, "--json", str(out)]) == 2
        captured = capsys.readouterr()
        assert f"cannot write --json {out}: {why}" in captured.err, captured.err
        assert captured.out == "", "planned before refusing"
    out = tmp_path / "x.json"
    assert main([command, *inputs, "--json", str(out)]) == 0
    assert json.loads(out.read_text())


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_a_non_finite_number_in_a_problem_document_is_refused_naming_the_field(
    tmp_path: Path, capsys, value: float
) -> None:
    doc = _rearrangement_problems()[0]
    doc["scene"]["tables"][0]["yaw"] = value
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(doc))  # NaN / Infinity: what Python's json reads back
    assert main(["solve", str(path), "--time-limit", "5"]) == 2
    err = capsys.readouterr().err
    assert f"{path}: scene.tables[0].yaw: must be a finite number, got {value}" in err, err
    assert "rest on a table" not in err
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps({"actions": []}))
    assert main(["validate", str(path), str(plan)]) == 2
    assert "scene.tables[0].yaw: must be a finite number" in capsys.readouterr().err


def test_a_non_finite_number_in_a_pickplace2d_document_is_refused(tmp_path: Path, capsys) -> None:
    doc = json.loads(EXAMPLE.read_text())
    doc["scene"]["blocks"][1]["x"] = float("nan")
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(doc))
    assert main(["solve", str(path)]) == 2
    assert "scene.blocks[1].x: must be a finite number, got nan" in capsys.readouterr().err
