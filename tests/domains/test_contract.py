"""The domain plugin contract: the registry, hooks a domain lacks, and the hooks of the 2-D
domains (plan validator, drawing, graph encoding), plus the validate / generate commands
reaching domains only through it."""

from __future__ import annotations

import copy
import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lazytamp.domains.hooks import EDGE_FEATURES, NODE_FEATURES, Drawing
from lazytamp.domains.registry import (
    DOMAINS,
    CheckedDocument,
    DomainPlugin,
    PlanError,
    ProblemDocument,
    UnknownDomainError,
    UnsupportedHook,
    domain_modules,
    domain_names,
    get_domain,
    load_document,
)
from lazytamp.domains.solve import solve_document
from lazytamp.planner.pddl.model import Atom
from lazytamp.planner.structs import LazyConfig, LazyResult, PDDLStreamProblem
from lazytamp.server.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = json.loads((ROOT / "examples" / "pickplace2d.json").read_text())
PICKPLACE = get_domain("pickplace2d")
BOTTLENECK = get_domain("bottleneck")


class Bare(DomainPlugin[dict[str, Any]]):
    """A plugin offering only the required hooks."""

    name = "bare"

    def check(self, doc: ProblemDocument) -> CheckedDocument[dict[str, Any]]:
        return CheckedDocument(doc, doc.scene)

    def build(self, checked: CheckedDocument[dict[str, Any]], seed: int = 0) -> PDDLStreamProblem:
        raise NotImplementedError

    def solution_to_json(
        self, checked: CheckedDocument[dict[str, Any]], result: LazyResult
    ) -> dict[str, Any]:
        return {}


def _solved_example() -> tuple[CheckedDocument[Any], dict[str, Any]]:
    checked, plugin = load_document(copy.deepcopy(EXAMPLE))
    _, solution = solve_document(copy.deepcopy(EXAMPLE), LazyConfig(), seed=0, time_limit=10.0)
    assert solution is not None
    return checked, solution


def test_registry_names_domains_and_refuses_unknown_ones() -> None:
    assert domain_names() == [
        "bottleneck",
        "continuous_tamp",
        "discrete_tamp",
        "pickplace2d",
        "rearrangement",
    ]
    assert "pickplace2d" in DOMAINS and len(domain_modules()) == 5
    with pytest.raises(UnknownDomainError, match="unknown domain 'nowhere'; installed: bottleneck"):
        get_domain("nowhere")


def test_choosing_a_2d_domain_does_not_load_pybullet() -> None:
    script = (
        "import sys\n"
        "from lazytamp.domains.registry import get_domain\n"
        "get_domain('pickplace2d'); get_domain('bottleneck')\n"
        "print(any(m.startswith('pybullet') for m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_hooks_a_domain_does_not_offer_say_so() -> None:
    bare = Bare()
    checked = bare.check(ProblemDocument(domain="bare", scene={}, goal=[]))
    for call, hook in [
        (lambda: bare.validate(checked, {}), "plan validator"),
        (lambda: bare.draw(checked), "drawing"),
        (lambda: bare.encode(checked), "graph encoding"),
        (lambda: bare.generate("f", "test", 1, 0), "problem generator"),
    ]:
        with pytest.raises(UnsupportedHook, match=f"domain 'bare' has no {hook}"):
            call()
    assert bare.check_document(checked.document) is checked.document
    doc = BOTTLENECK.generate("bottleneck", "test", 1, seed=0)[0]
    with pytest.raises(UnsupportedHook, match="'bottleneck' has no graph encoding"):
        BOTTLENECK.encode(BOTTLENECK.check(doc))


def test_2d_plan_validator_replays_the_solution_json() -> None:
    checked, solution = _solved_example()
    verdict = PICKPLACE.validate(checked, solution)
    assert verdict.valid and verdict.violation is None
    assert verdict.actions == len(solution["plan"])
    # a place outside its region: the verdict names that action
    bad = copy.deepcopy(solution)
    last = len(bad["plan"]) - 1
    bad["plan"][last]["values"]["?p"] += 10.0
    verdict = PICKPLACE.validate(checked, bad)
    assert not verdict.valid and verdict.action == last
    assert verdict.violation.startswith(f"step {last}:")
    # only the first action: the goal is not reached
    short = dict(solution, plan=solution["plan"][:1])
    verdict = PICKPLACE.validate(checked, short)
    assert not verdict.valid and verdict.action is None and "goal" in verdict.violation
    with pytest.raises(PlanError, match=r"plan\.0\.values"):
        PICKPLACE.validate(checked, {"plan": [{"action": "pick"}]})
    with pytest.raises(PlanError, match=r"\?g"):
        PICKPLACE.validate(checked, {"plan": [{"action": "pick", "values": {"?b": "b1"}}]})


def test_bottleneck_plan_validator() -> None:
    doc = BOTTLENECK.generate("bottleneck", "test", 1, seed=0)[0].model_dump(mode="json")
    result, solution = solve_document(doc, LazyConfig(), seed=0, time_limit=5.0)
    assert result.solved and solution is not None
    checked = BOTTLENECK.check(ProblemDocument.model_validate(doc))
    assert BOTTLENECK.validate(checked, solution).valid
    bad = copy.deepcopy(solution)
    bad["plan"] = [a for a in bad["plan"] if a["action"] != "open-lid"]
    verdict = BOTTLENECK.validate(checked, bad)
    assert not verdict.valid and "closed" in verdict.violation


def _is_plain_data(drawing: Drawing) -> None:
    json.dumps(dataclasses.asdict(drawing))


def test_pickplace2d_drawing() -> None:
    checked = PICKPLACE.check(ProblemDocument.model_validate(EXAMPLE))
    drawing = PICKPLACE.draw(checked)
    _is_plain_data(drawing)
    scene = checked.scene
    for b in scene.blocks:
        body = drawing.body(b.name)
        assert body.shape == "box" and body.kind == "block"
        assert body.position == (b.x, 0.0, b.height / 2)
        assert body.size[0] == b.width and body.size[2] == b.height
    for r in scene.regions:
        assert drawing.body(r.name).size[0] == pytest.approx(r.hi - r.lo)
    assert drawing.body("red").color[0] > drawing.body("red").color[2]
    assert {b.kind for b in drawing.bodies} == {"region", "block", "robot"}
    assert [(g.body, g.target) for g in drawing.goals] == [(f[1], f[2]) for f in checked.goal]


def test_bottleneck_drawing() -> None:
    doc = BOTTLENECK.generate("bottleneck", "test", 2, seed=0)[1]
    checked = BOTTLENECK.check(doc)
    drawing = BOTTLENECK.draw(checked)
    _is_plain_data(drawing)
    kinds = [b.kind for b in drawing.bodies]
    assert kinds.count("bin") == 2 and kinds.count("block") == 2 and kinds.count("lid") == 1
    assert kinds.count("obstacle") == len(checked.scene.bins[0].clutter)
    assert len(drawing.goals) == 2 * len(checked.goal)  # each stored block: either bin


def test_pickplace2d_encoding() -> None:
    checked = PICKPLACE.check(ProblemDocument.model_validate(EXAMPLE))
    scene = checked.scene
    enc = PICKPLACE.encode(checked)
    n = len(scene.regions) + len(scene.blocks)
    assert enc.nodes.shape == (n, len(NODE_FEATURES)) and enc.nodes.dtype == np.float32
    assert enc.edge_features.shape == (len(enc.edges), len(EDGE_FEATURES))
    b1 = enc.index("b1")
    assert enc.nodes[b1, NODE_FEATURES.index("is_block")] == 1.0
    assert enc.nodes[enc.index("red"), NODE_FEATURES.index("is_table")] == 1.0
    # one edge each way per related pair: every block's start region, every goal region
    pairs = {(enc.names[i], enc.names[j]) for i, j in enc.edges}
    for b in scene.blocks:
        assert (b.name, "start") in pairs and ("start", b.name) in pairs
    goal_block, goal_region = checked.goal[0][1], checked.goal[0][2]
    k = next(
        k
        for k, (i, j) in enumerate(enc.edges)
        if (enc.names[i], enc.names[j]) == (goal_block, goal_region)
    )
    assert list(enc.edge_features[k, :4]) == [0.0, 0.0, 1.0, 0.0]
    # a state where the goal block is held: held flag set, position unknown, no longer above
    state = {a for a in PICKPLACE.build(checked).init if goal_block not in a.args}
    state.add(Atom("holding", (goal_block, "#g")))
    held = PICKPLACE.encode(checked, state)
    i = held.index(goal_block)
    assert held.nodes[i, NODE_FEATURES.index("held")] == 1.0
    assert list(held.nodes[i, :3]) == [0.0, 0.0, 0.0]
    assert (goal_block, "start") not in {(held.names[a], held.names[b]) for a, b in held.edges}


def test_validate_command_goes_through_the_plugin(tmp_path: Path, capsys) -> None:
    _, solution = _solved_example()
    prob, plan = tmp_path / "p.json", tmp_path / "plan.json"
    prob.write_text(json.dumps(EXAMPLE))
    plan.write_text(json.dumps({"status": "solved", "solution": solution}))
    assert main(["validate", str(prob), str(plan)]) == 0
    assert f"valid: {len(solution['plan'])} actions" in capsys.readouterr().out
    plan.write_text(json.dumps({"plan": [{"action": "pick"}]}))
    assert main(["validate", str(prob), str(plan)]) == 2
    assert f"{plan}: plan.0.values" in capsys.readouterr().err
    prob.write_text(json.dumps(dict(EXAMPLE, domain="nowhere")))
    assert main(["validate", str(prob), str(plan)]) == 2
    assert "domain: unknown domain 'nowhere'" in capsys.readouterr().err


def test_generate_command_goes_through_the_plugin(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    args = ["generate", "--domain", "pickplace2d", "--family", "growing", "--count", "3"]
    assert main([*args, "--seed", "2", "--out", str(out), "--quiet"]) == 0
    files = sorted(out.glob("*.json"))
    expected = PICKPLACE.generate("growing", "test", 3, 2)
    assert [f.stem for f in files] == sorted(d.name for d in expected)
    assert json.loads(files[0].read_text()) == sorted(expected, key=lambda d: d.name)[0].model_dump(
        mode="json"
    )
    assert main(["generate", "--domain", "nowhere", "--family", "x", "--out", str(out)]) == 2
    assert "unknown domain 'nowhere'" in capsys.readouterr().err
    bad = ["generate", "--domain", "pickplace2d", "--family", "stacking", "--out", str(out)]
    assert main(bad) == 2
    assert "unknown family 'stacking' for domain 'pickplace2d'" in capsys.readouterr().err
