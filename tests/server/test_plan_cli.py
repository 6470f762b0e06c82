"""``lazytamp plan``: IPC output, statistics line, --json, exit codes 0 / 1 / 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lazytamp.planner.classical.validate import check_plan
from lazytamp.server.cli import main
from tests.planner.hand_domains import (
    BRIEFCASE_DOMAIN,
    BRIEFCASE_PROBLEM,
    ROADS_DOMAIN,
    ROADS_PROBLEM,
)
from tests.server.conftest import lazytamp

UNSOLVABLE = BRIEFCASE_PROBLEM.replace(
    "(:goal (and (at d1 office) (at d2 office) (at-b home)",
    "(:goal (and (at d1 office) (not (at-b office)) (not (at-b home))",
)


@pytest.fixture
def files(tmp_path: Path):
    def write(name: str, text: str) -> str:
        path = tmp_path / name
        path.write_text(text)
        return str(path)

    return write


def test_solved_prints_ipc_plan_and_statistics(files, capsys, tmp_path):
    dom, prob = files("d.pddl", ROADS_DOMAIN), files("p.pddl", ROADS_PROBLEM)
    out_json = tmp_path / "out.json"
    code = main(["plan", dom, prob, "--priority", "astar", "--heuristic", "hmax",
                 "--json", str(out_json)])  # fmt: skip
    assert code == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[:3] == ["(drive s x)", "(drive x y)", "(drive y t)"]
    assert len(lines) == 4
    stats = lines[3]
    assert "expansions" in stats and "generated" in stats and "seconds" in stats
    data = json.loads(out_json.read_text())
    assert data["status"] == "solved" and data["plan"] == lines[:3] and data["cost"] == 7
    assert data["expansions"] >= 1 and data["generated"] >= 1 and data["seconds"] >= 0


def test_beam_search_option(files, capsys):
    from lazytamp.planner.pddl import parse_domain, parse_problem

    dom, prob = files("d.pddl", BRIEFCASE_DOMAIN), files("p.pddl", BRIEFCASE_PROBLEM)
    code = main(["plan", dom, prob, "--search", "beam", "--beam-width", "3", "--heuristic", "hff"])
    assert code == 0
    plan = [line for line in capsys.readouterr().out.splitlines() if line.startswith("(")]
    d = parse_domain(BRIEFCASE_DOMAIN)
    assert check_plan(d, parse_problem(BRIEFCASE_PROBLEM, domain=d), plan).valid


def test_exhausted_search_exits_1_and_says_so(files, capsys, tmp_path):
    dom, prob = files("d.pddl", BRIEFCASE_DOMAIN), files("p.pddl", UNSOLVABLE)
    out_json = tmp_path / "o.json"
    assert main(["plan", dom, prob, "--json", str(out_json)]) == 1
    captured = capsys.readouterr()
    assert "search space exhausted" in captured.err
    assert not [line for line in captured.out.splitlines() if line.startswith("(")]
    assert json.loads(out_json.read_text())["status"] == "exhausted"


def test_time_limit_exits_1_and_says_so(files, capsys, monkeypatch):
    import lazytamp.planner.classical.planning as classical

    # a search that never ends on its own: an infinite chain of fresh states
    class Endless:
        def root(self):
            return classical.Node(0, None, None, 0.0, 0)

        def children(self, node):
            return [classical.Node(node.state + 1, node, None, node.g + 1, node.depth + 1)]

        def is_goal(self, node):
            return False

        @staticmethod
        def state_key(node):
            return node.state

    monkeypatch.setattr(classical, "ClassicalSpace", lambda task, should_stop=None: Endless())
    monkeypatch.setattr(
        classical, "make_state_heuristic", lambda name, task, should_stop=None: lambda s: 1.0
    )
    dom, prob = files("d.pddl", ROADS_DOMAIN), files("p.pddl", ROADS_PROBLEM)
    assert main(["plan", dom, prob, "--time-limit", "0.2"]) == 1
    assert "time limit reached" in capsys.readouterr().err


def test_bad_pddl_exits_2_with_file_line_col(files, capsys):
    dom = files("d.pddl", ROADS_DOMAIN)
    prob = files("p.pddl", ROADS_PROBLEM.replace("(road s t)", "(road s t"))
    assert main(["plan", dom, prob]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "p.pddl:" in err[0] and "Traceback" not in err[0]
    line_col = err[0].split("p.pddl:")[1].split(":")[:2]
    assert all(part.isdigit() for part in line_col)


def test_missing_file_exits_2(files, capsys, tmp_path):
    dom = files("d.pddl", ROADS_DOMAIN)
    assert main(["plan", dom, str(tmp_path / "nope.pddl")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"lazytamp plan: no such file: {tmp_path / 'nope.pddl'}"


def test_console_script_end_to_end(files):
    dom, prob = files("d.pddl", ROADS_DOMAIN), files("p.pddl", ROADS_PROBLEM)
    proc = lazytamp("plan", dom, prob, "--priority", "astar")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0] == "(drive s x)"
    bad = lazytamp("plan", dom, dom)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_the_time_limit_covers_parsing_and_grounding(files, capsys, tmp_path):
    import gc

    from tests.planner.deadline_inputs import TRI_DOMAIN

    dom = files("tri.pddl", TRI_DOMAIN)
    out_json = tmp_path / "o.json"
    # what the earlier tests of a suite left stays out of the collector's full passes (a
    # command runs in a fresh process)
    gc.collect()
    gc.freeze()
    try:
        _time_limit_cases(files, capsys, dom, out_json)
    finally:
        gc.unfreeze()


def _time_limit_cases(files, capsys, dom, out_json):
    import time

    from tests.planner.deadline_inputs import tri_problem

    for problem, phase in (
        (tri_problem(3, links=150_000), "parsing"),
        (tri_problem(150), "grounding"),
    ):
        prob = files("p.pddl", problem)
        t0 = time.perf_counter()
        assert main(["plan", dom, prob, "--time-limit", "0.3", "--json", str(out_json)]) == 1
        assert time.perf_counter() - t0 <= 0.3 + 0.5
        assert f"time limit reached during {phase}" in capsys.readouterr().err
        data = json.loads(out_json.read_text())
        assert data["status"] == "time-limit" and data["phase"] == phase
