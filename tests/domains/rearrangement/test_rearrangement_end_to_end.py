"""End to end: a small problem of each family solved by LAZY(A*, h_add), plan accepted by the
replay validator (the plugin's ``validate`` hook)."""

from __future__ import annotations

import pytest

from lazytamp.domains.rearrangement.generators import FAMILIES
from lazytamp.domains.rearrangement.plan_format import load_plan
from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.structs import LazyConfig


def smallest(family: str):  # noqa: ANN201
    split = "train" if family != "distractors" else "test"
    docs = PLUGIN.generate(family, split, 8, 0)
    return min(docs, key=lambda d: (len(d.scene["blocks"]), len(d.goal)))


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.parametrize("family", FAMILIES)
def test_family_solved_and_validated(family: str) -> None:
    doc = PLUGIN.check(smallest(family))
    problem = PLUGIN.build(doc, seed=0)
    result = lazy(problem, LazyConfig(priority="astar", heuristic="hadd"), time_limit=20, seed=0)
    assert result.solved, f"{doc.name}: {result.status} {result.message}"
    solution = PLUGIN.solution_to_json(doc, result)
    plan = load_plan(solution)
    assert len(plan.actions) == len(result.plan or [])
    verdict = PLUGIN.validate(doc, solution)
    assert verdict.valid, verdict.violation
    assert verdict.actions == len(plan.actions)
