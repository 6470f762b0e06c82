"""bench/pddlstream_examples.py: the parse coverage of every PDDLStream file pair under a
folder (an error with its file:line:col, what planning refuses), the problems it poses on the
examples it knows, and a clean skip when the folder is absent."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench import pddlstream_examples as bench

DOMAIN = """(define (domain d)
  (:predicates (p ?x) (q ?x))
  (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))
"""
STREAMS = "(define (stream s) (:stream t :inputs (?x) :domain (p ?x) :certified (p ?x)))\n"


def test_absent_folder_is_skipped_cleanly(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert bench.main([str(tmp_path / "nowhere"), "--json", str(out)]) == 0
    assert "skipped" in json.loads(out.read_text())
    assert capsys.readouterr().out.startswith("skipped:")


def test_coverage_names_each_pairs_error_and_what_planning_refuses(tmp_path):
    good, bad, opt = tmp_path / "good", tmp_path / "bad", tmp_path / "nested" / "opt"
    for folder in (good, bad, opt):
        folder.mkdir(parents=True)
        (folder / "domain.pddl").write_text(DOMAIN)
    (good / "stream.pddl").write_text(STREAMS)
    (good / "stream_more.pddl").write_text(STREAMS.replace("stream t", "stream u"))
    (bad / "stream.pddl").write_text(STREAMS.replace(":certified (p ?x)", ":certified (p ?y)"))
    (opt / "stream.pddl").write_text("(define (stream o)\n  (:optimizer g (:objective c)))\n")
    figures = bench.report(tmp_path, time_limit=1.0)
    rows = {r["pair"]: r for r in figures["pairs"]}
    assert (figures["parsed"], figures["total"]) == (2, 3)
    assert rows["good"]["streams"] == ["stream.pddl", "stream_more.pddl"]
    assert rows["good"]["declares"]["streams"] == 2
    assert rows["bad"]["domain_parses"] and not rows["bad"]["streams_parse"]
    assert rows["bad"]["error"] == (
        f"{bad / 'stream.pddl'}:1:73: variable ?y in :certified of stream 't' is not an input"
    )
    assert rows["nested/opt"]["refused_when_planning"] == [
        f"optimizer 'g' at {opt / 'stream.pddl'}:2:3"
    ]
    assert figures["problems"] == []  # none of these is an example the script poses problems on


EXAMPLES = Path(__file__).resolve().parents[2] / ".." / "shared" / "benchmarks" / "pddlstream"


@pytest.mark.shared
@pytest.mark.skipif(not EXAMPLES.is_dir(), reason=f"PDDLStream examples absent: {EXAMPLES}")
def test_the_shared_examples_parse_and_the_posed_problems_run(tmp_path):
    out = tmp_path / "r.json"
    assert bench.main([str(EXAMPLES), "--json", str(out), "--time-limit", "5"]) == 0
    figures = json.loads(out.read_text())
    assert figures["parsed"] == figures["total"] >= 3
    by_name = {p["problem"]: p for p in figures["problems"]}
    pick = by_name["discrete_tamp/pick"]
    assert pick["solved"] and pick["cost"] == 5 and pick["length"] == 2
    assert all("status" in p and "message" in p for p in figures["problems"])
    assert by_name["discrete_tamp/move-one"]["solved"]  # a place at a pose the init gives
    assert {f"continuous_tamp/{n}" for n in bench.WORLDS} <= set(by_name)


@pytest.mark.shared
@pytest.mark.skipif(not EXAMPLES.is_dir(), reason=f"PDDLStream examples absent: {EXAMPLES}")
@pytest.mark.parametrize("seed", [0, 1, 3])  # dual, seed 3: feedback on zero-cost moves
@pytest.mark.parametrize("name", sorted(bench.WORLDS))
def test_continuous_tamp_problems_solve_from_the_unmodified_files_and_replay(name, seed):
    """Every continuous_tamp problem of the examples' README, posed on the example domain and
    stream files as they are, is solved through PDDLStream's entry point, and the plan passes the
    geometric replay (moves between known and sampled confs, picks and places from IK confs, no
    overlap, the goal with the robots back at their start confs)."""
    row = bench.solve_problem(
        f"continuous_tamp/{name}",
        bench.PROBLEMS["continuous_tamp"][name](EXAMPLES / "continuous_tamp", seed),
        time_limit=30.0,
        seed=seed,
    )
    assert row["solved"], row["message"]
    assert row["valid"], row.get("replay")
    assert row["plan"][-1].startswith("move")  # the return to a start conf: a known value


def _mirror_plan(carry=bench.CARRY):
    g = bench.GRASP
    q0, above, there = bench.Q0, (-2.0, carry), (2.0, carry)
    return [
        ("move", ("r0", q0, (q0, above), above)),
        ("pick", ("r0", "a", (-2.0, 0.0), g, above)),
        ("move", ("r0", above, (above, there), there)),
        ("place", ("r0", "a", (2.0, 0.0), g, there)),
        ("move", ("r0", there, (there, q0), q0)),
    ]


def test_the_replay_accepts_a_valid_plan_and_names_what_fails():
    world = bench.WORLDS["mirror"](0)
    assert bench.replay(world, _mirror_plan()) is None
    assert "does not hold" in bench.replay(world, _mirror_plan()[:-1])  # r0 not back at start
    moved = _mirror_plan()
    moved[2] = ("move", ("r0", (-2.0, 5.0), ((-2.0, 5.0), (2.0, 5.0)), (2.0, 5.0)))
    moved.insert(2, moved[2])  # two moves in a row
    assert "cannot move" in bench.replay(world, moved)
    assert "IK conf" in bench.replay(world, _mirror_plan(carry=4.0))
    blocked = bench.WORLDS["blocked"](0)  # b sits at 7.5: placing a at 8 collides
    plan = [
        ("move", ("r0", bench.Q0, (bench.Q0, (0.0, 5.0)), (0.0, 5.0))),
        ("pick", ("r0", "a", (0.0, 0.0), bench.GRASP, (0.0, 5.0))),
        ("move", ("r0", (0.0, 5.0), ((0.0, 5.0), (8.0, 5.0)), (8.0, 5.0))),
        ("place", ("r0", "a", (8.0, 0.0), bench.GRASP, (8.0, 5.0))),
    ]
    assert "collides with b" in bench.replay(blocked, plan)


@pytest.mark.shared
@pytest.mark.skipif(not EXAMPLES.is_dir(), reason=f"PDDLStream examples absent: {EXAMPLES}")
@pytest.mark.parametrize("name", sorted(bench.DISCRETE))
def test_discrete_tamp_problems_solve_from_the_unmodified_files_and_replay(name):
    """discrete_tamp's problems, on the example files as they are, solve and pass the grid replay;
    ``place-beside`` places a block while another is down: the place's (not (Unsafe ?p)), whose
    axiom negates test-cfree's (CFree ?p ?p2), plans one collision test per other block."""
    row = bench.solve_problem(
        f"discrete_tamp/{name}",
        bench.PROBLEMS["discrete_tamp"][name](EXAMPLES / "discrete_tamp", 0),
        time_limit=20.0,
    )
    assert row["solved"], row["message"]
    assert row["valid"], row.get("replay")
    if name == "place-beside":
        assert row["plan"][-1] == "place b0 (3, 0) (3, 1)"


@pytest.mark.shared
@pytest.mark.skipif(not EXAMPLES.is_dir(), reason=f"PDDLStream examples absent: {EXAMPLES}")
def test_baseline_runs_both_checkouts_side_by_side(tmp_path, capsys):
    out = tmp_path / "r.json"
    tree = Path(__file__).resolve().parents[2]  # this checkout as its own baseline
    argv = [str(EXAMPLES), "--json", str(out), "--time-limit", "5", "--seeds", "1"]
    assert bench.main([*argv, "--baseline", str(tree), "--repeat", "1"]) == 0
    figures = json.loads(out.read_text())
    rows = figures["baseline"]["rows"]
    assert [r["problem"] for r in rows] == [p["problem"] for p in figures["problems"]]
    assert len(rows) >= 9 and all(r["same_results"] for r in rows)
    assert all(r["ratio"] > 0 and r["baseline_median_cpu_s"] > 0 for r in rows)
    assert "x), same results" in capsys.readouterr().out
