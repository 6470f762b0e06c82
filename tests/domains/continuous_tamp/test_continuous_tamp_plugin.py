"""The continuous_tamp plugin: its own PDDL solves the example's six problems (replay-checked),
so do the example's unmodified files, the example document through ``lazytamp solve``, the plan
validator names tampering, the drawing, and the hooks it lacks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lazytamp.domains.continuous_tamp.scene import FAMILIES, problem
from lazytamp.domains.registry import (
    ProblemDocument,
    UnsupportedHook,
    domain_names,
    get_domain,
    load_document,
)
from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.structs import LazyConfig
from lazytamp.server.cli import main

ROOT = Path(__file__).resolve().parents[3]
HERE = ROOT / "domains" / "continuous_tamp"
EXAMPLES = (ROOT / ".." / "shared" / "benchmarks" / "pddlstream" / "continuous_tamp").resolve()
EXAMPLE = ROOT / "examples" / "continuous_tamp_blocked.json"
PLUGIN = get_domain("continuous_tamp")


def _solve(doc: ProblemDocument, seed: int, folder: Path | None = None) -> dict:
    checked = PLUGIN.check(doc)
    problem_ = (
        PLUGIN.build(checked, seed) if folder is None else PLUGIN.build_from(checked, folder, seed)
    )
    assert problem_.known_values and problem_.name == doc.name
    result = lazy(problem_, LazyConfig(), time_limit=30.0, seed=seed)
    assert result.status == "solved", (doc.name, seed, result.message)
    solution = json.loads(json.dumps(PLUGIN.solution_to_json(checked, result)))
    assert solution["violations"] == [], solution["violations"]
    verdict = PLUGIN.validate(checked, solution)
    assert verdict.valid and verdict.actions == len(result.plan or []), verdict
    return solution


def test_the_domain_is_registered():
    assert "continuous_tamp" in domain_names()
    assert PLUGIN.families == FAMILIES
    with pytest.raises(UnsupportedHook, match="'continuous_tamp' has no graph encoding"):
        PLUGIN.encode(PLUGIN.check(problem("tight")))


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("name", FAMILIES)
def test_the_examples_problems_solve_on_the_domains_own_pddl_and_replay(name, seed):
    solution = _solve(problem(name, seed), seed)
    assert solution["plan"][-1]["action"] == "move"  # back to the start conf


def test_generated_variations_solve():
    for family in ("tight", "cook"):
        for doc in PLUGIN.generate(family, "test", 2, seed=1):
            _solve(doc, 0)


def test_the_validator_names_the_first_tampered_action():
    doc = problem("blocked")
    solution = _solve(doc, 0)
    checked = PLUGIN.check(doc)
    place = next(i for i, a in enumerate(solution["plan"]) if a["action"] == "place")
    bad = json.loads(json.dumps(solution))
    conf = bad["plan"][place]["values"]
    key = list(conf)[-1]  # the place's conf
    conf[key] = [conf[key][0] + 1.0, conf[key][1]]
    verdict = PLUGIN.validate(checked, bad)
    assert not verdict.valid and verdict.action == place, verdict
    assert verdict.violation.startswith(f"step {place}: place: robot r0")
    short = {**solution, "plan": solution["plan"][:-1]}
    verdict = PLUGIN.validate(checked, short)
    assert not verdict.valid and verdict.action is None and "does not hold" in verdict.violation


def test_its_pddl_is_its_own_text():
    """The domain ships its own wording of the example's files, not a copy."""
    for name in ("domain.pddl", "stream.pddl"):
        own = (HERE / name).read_text()
        assert "continuous-tamp" in own
        if EXAMPLES.is_dir():
            assert own != (EXAMPLES / name).read_text()


@pytest.mark.shared
@pytest.mark.skipif(not EXAMPLES.is_dir(), reason=f"PDDLStream's examples absent: {EXAMPLES}")
@pytest.mark.parametrize("name", FAMILIES)
def test_the_examples_problems_solve_on_the_unmodified_example_files(name):
    """The same documents built over PDDLStream's own continuous_tamp domain and stream files,
    as they are, solve and pass the plugin's geometric replay."""
    _solve(problem(name, 0), 0, folder=EXAMPLES)


def test_the_example_document_solves_through_the_cli(tmp_path, capsys):
    out = tmp_path / "solution.json"
    assert main(["solve", str(EXAMPLE), "--time-limit", "30", "--json", str(out)]) == 0
    assert "status=solved" in capsys.readouterr().out
    assert main(["validate", str(EXAMPLE), str(out)]) == 0
    checked, plugin = load_document(json.loads(EXAMPLE.read_text()))
    assert plugin is PLUGIN and checked.document == problem("blocked")


def test_the_drawing_has_regions_blocks_robots_and_goal_markers():
    checked = PLUGIN.check(problem("mirror"))
    drawing = PLUGIN.draw(checked)
    kinds = {b.name: b.kind for b in drawing.bodies}
    assert kinds == {"grey": "region", "red": "region", "a": "block", "r0": "robot", "r1": "robot"}
    block = next(b for b in drawing.bodies if b.name == "a")
    assert block.position[0] == -2.0 and block.size[0] == 2.0
    assert [(g.body, g.target) for g in drawing.goals] == [("a", "goal-a")]
    assert drawing.goals[0].position[0] == 2.0
