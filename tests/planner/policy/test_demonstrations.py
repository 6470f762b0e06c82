"""Demonstrations along a LAZY(h_add) solution of a small generated problem: one example per
action, each target the solution's action; the fresh space's sampled-object names are
reproducible but not LAZY's, so steps are matched by initial objects and CG keys."""

from __future__ import annotations

from dataclasses import dataclass, replace
from types import SimpleNamespace
from typing import Any

import pytest

from lazytamp.domains.registry import get_domain
from lazytamp.domains.solve import load
from lazytamp.planner.lazy.algorithm import lazy_on_space
from lazytamp.planner.lazy.cg import instance_key, is_optimistic, output_key
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.policy.demonstrations import (
    DemonstrationError,
    DemonstrationStep,
    demonstration_examples,
    operator_vocabulary,
    parse_step,
)
from lazytamp.planner.policy.examples import action_choice
from lazytamp.planner.policy.graph import GraphObject, encode_graph
from lazytamp.planner.structs import BoundAction, LazyConfig, PDDLStreamProblem
from tests.planner.lazy_fake_space import FakeSpace

pytestmark = pytest.mark.timeout(120)


@dataclass
class Solved:
    problem: PDDLStreamProblem
    plan: list[BoundAction]
    keys: dict[str, str]


@pytest.fixture(scope="module")
def solved() -> Solved:
    """A small train problem solved by LAZY(h_add) in a space whose CG keys we keep."""
    plugin = get_domain("rearrangement")
    doc = plugin.generate("random", "train", 1, 1)[0]
    checked, plugin = load(doc.model_dump(mode="json"))
    problem = replace(plugin.build(checked, seed=1), encoder=plugin.encoder(checked))
    space = SkeletonSpace(problem, heuristic="hadd")
    result = lazy_on_space(space, problem, LazyConfig(), time_limit=60, seed=1)
    assert result.solved and result.plan, result.message
    keys = {a: space.object_keys[a] for s in result.plan for a in s.args if is_optimistic(a)}
    return Solved(problem, result.plan, keys)


@pytest.mark.parametrize("with_keys", [True, False])
def test_one_example_per_action_with_the_plans_action_as_target(
    solved: Solved, with_keys: bool
) -> None:
    examples = demonstration_examples(
        solved.problem, solved.plan, solved.keys if with_keys else None
    )
    assert len(examples) == len(solved.plan)
    operators = operator_vocabulary(solved.problem)
    assert operators == tuple(sorted(a.name for a in solved.problem.domain.actions))
    for ex, step in zip(examples, solved.plan, strict=True):
        chosen = ex.actions[ex.target]
        assert chosen.operator == step.name
        assert chosen == action_choice(ex.graph, step.name, step.args)
        assert all(a.operator in operators for a in ex.actions)
        assert len(ex.actions) >= 1
    # the first graph is the initial state's
    encoder = solved.problem.encoder
    assert encoder is not None
    root = SkeletonSpace(solved.problem, heuristic="zero").root()
    assert examples[0].graph.names == encoder(root.state).names


def test_fresh_spaces_name_sampled_objects_alike(solved: Solved) -> None:
    def walk() -> list[tuple[str, ...]]:
        space = SkeletonSpace(solved.problem, heuristic="zero")
        node, out = space.root(), []
        for step in solved.plan:
            for c in space.children(node):
                assert c.action is not None
                if c.action.name == step.name and all(
                    a == b or (is_optimistic(a) and is_optimistic(b))
                    for a, b in zip(c.action.args, step.args, strict=True)
                ):
                    node = c
                    out.append(c.action.args)
                    break
        return out

    first = walk()
    assert len(first) == len(solved.plan)
    assert walk() == first  # re-expanding the same nodes of a fresh space: the same names


def test_matching_does_not_depend_on_the_solutions_names(solved: Solved) -> None:
    """Renaming every sampled object of the solution changes no example."""
    names: dict[str, str] = {}
    renamed = [
        DemonstrationStep(
            s.name,
            tuple(
                names.setdefault(a, f"#o{9000 + len(names)}") if is_optimistic(a) else a
                for a in s.args
            ),
        )
        for s in solved.plan
    ]
    keys = {names[k]: v for k, v in solved.keys.items()}
    base = demonstration_examples(solved.problem, solved.plan, solved.keys)
    for k in (keys, None):
        got = demonstration_examples(solved.problem, renamed, k)
        assert [(e.target, e.actions) for e in got] == [(e.target, e.actions) for e in base]


def test_a_step_matching_no_child_is_named(solved: Solved) -> None:
    steps = [DemonstrationStep(s.name, s.args) for s in solved.plan]
    bad = steps[1]
    steps[1] = DemonstrationStep(
        bad.name, tuple("nosuch" if a == bad.args[0] else a for a in bad.args)
    )
    with pytest.raises(DemonstrationError, match=r"step 2 of .*nosuch.* matches no child") as info:
        demonstration_examples(solved.problem, steps)
    assert "its children: (" in str(info.value)


def test_a_wrong_cg_key_matches_nothing(solved: Solved) -> None:
    keys = {k: "not-a-key" for k in solved.keys}
    with pytest.raises(DemonstrationError, match="step 1 of"):
        demonstration_examples(solved.problem, solved.plan, keys)


def test_a_skeleton_short_of_the_goal(solved: Solved) -> None:
    short = solved.plan[:-1]
    with pytest.raises(DemonstrationError, match="does not reach the goal"):
        demonstration_examples(solved.problem, short, solved.keys)
    assert len(
        demonstration_examples(solved.problem, short, solved.keys, require_goal=False)
    ) == len(short)


def test_a_problem_without_encoder(solved: Solved) -> None:
    with pytest.raises(DemonstrationError, match="no state encoder"):
        demonstration_examples(replace(solved.problem, encoder=None), solved.plan)


def test_parse_step() -> None:
    step = parse_step("(pick b1 #o3 table)")
    assert step == DemonstrationStep("pick", ("b1", "#o3", "table"))
    assert parse_step(str(step)) == step
    with pytest.raises(DemonstrationError, match="empty action"):
        parse_step("()")


class _KeyedFakeSpace(FakeSpace):
    """The hand-built space with the real space's ``object_keys`` (name -> CG key)."""

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.object_keys: dict[str, str] = {}

    def children(self, node: Any) -> Any:
        kids = super().children(node)
        for k in kids:
            for inst in k.action.streams:
                for i, o in enumerate(inst.outputs):
                    self.object_keys[o] = output_key(inst.key, i)
        return kids


# two picks of "a" differ only in how the grasp is sampled; only the second one's place reaches
# the goal
_TIES = {
    "s0": [
        ("pick", ("a",), [("grasp-x", ("a",), 1)], "s1"),
        ("pick", ("a",), [("grasp-y", ("a",), 1)], "s2"),
    ],
    "s1": [("place", ("a",), [("pose", ("^0",), 1)], "dead")],
    "s2": [("place", ("a",), [("pose", ("^0",), 1)], "goal")],
}
_TIED_SKELETON = [
    DemonstrationStep("pick", ("a", "#o50")),
    DemonstrationStep("place", ("a", "#o51")),
]


def _fake_problem() -> Any:
    graph = encode_graph(
        [GraphObject("a", "block", (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))], set(), set()
    )
    return SimpleNamespace(name="fake", encoder=lambda state: graph)


@pytest.mark.parametrize("grasp_stream", [None, "grasp-y"])
def test_ties_are_resolved_by_backtracking_or_by_cg_key(grasp_stream: str | None) -> None:
    """Without keys the first pick is tried, leads away from the goal and is backtracked; with
    the grasp's CG key the second pick is matched at once."""
    space = _KeyedFakeSpace(_TIES, "s0", {"goal"})
    keys = None
    if grasp_stream is not None:
        keys = {"#o50": output_key(instance_key(grasp_stream, ["a"]), 0)}
    examples = demonstration_examples(_fake_problem(), _TIED_SKELETON, keys, space=space)
    assert [e.target for e in examples] == [1, 0]
    assert [len(e.actions) for e in examples] == [2, 1]


def test_a_cg_key_that_leads_away_from_the_goal() -> None:
    space = _KeyedFakeSpace(_TIES, "s0", {"goal"})
    keys = {"#o50": output_key(instance_key("grasp-x", ["a"]), 0)}
    with pytest.raises(DemonstrationError, match="does not reach the goal"):
        demonstration_examples(_fake_problem(), _TIED_SKELETON, keys, space=space)
