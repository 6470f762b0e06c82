"""h_add / h_max / h_ff / goal-count on the optimistic problem (planner.optimistic), hand-checked."""

from __future__ import annotations

import math

import pytest

from lazytamp.planner.lazy.optimistic import OptimisticHeuristic, placeholder
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.pddl.model import And
from tests.planner.pickplace_problem import atom, make_problem


def _path(space, texts):
    node = space.root()
    for t in texts:
        node = next(c for c in space.children(node) if str(c.action).startswith(t))
    return node


def test_one_pick_and_place_needed_gives_two():
    space = SkeletonSpace(make_problem(2), heuristic="hadd")
    root = space.root()
    assert space.heuristic(root) == 2.0  # pick b1 + place b1 on blue (On is derived, cost 0)
    pick = _path(space, ["(pick b1"])
    assert space.heuristic(pick) == 1.0
    on_blue = next(c for c in space.children(pick) if c.action.args[-1] == "blue")
    on_red = next(c for c in space.children(pick) if c.action.args[-1] == "red")
    assert space.heuristic(on_blue) == 0.0
    # A pose sampled on red never supports On(b1, blue): the placeholder keeps the region.
    assert space.heuristic(on_red) == 2.0


def test_additive_vs_max_and_negation_ignored():
    goal = And((atom("on", "b1", "blue"), atom("on", "b2", "blue")))
    problem = make_problem(2, goal=goal)  # b2 is locked: ignored (negative precondition)
    assert SkeletonSpace(problem, heuristic="hadd").heuristic(SkeletonSpace(problem).root()) == 4.0
    space = SkeletonSpace(problem, heuristic="hmax")
    assert space.heuristic(space.root()) == 2.0
    space = SkeletonSpace(problem, heuristic="hff")
    assert space.heuristic(space.root()) == 4.0
    space = SkeletonSpace(problem, heuristic="goalcount")
    assert space.heuristic(space.root()) == 1.0  # one (artificial) goal fact unreached


def test_unreachable_goal_is_a_dead_end_and_zero_heuristic():
    problem = make_problem(2, goal=atom("on", "b1", "green"))  # green is no Region: no pose there
    space = SkeletonSpace(problem, heuristic="hadd")
    assert space.heuristic(space.root()) == math.inf
    space = SkeletonSpace(problem, heuristic="zero")
    assert space.heuristic(space.root()) == 0.0


def test_relaxed_task_uses_placeholders_and_reachability():
    h = OptimisticHeuristic(make_problem(2), "hadd")
    assert placeholder("ik", ("b1", "#o3", "#o1"), 0) == "#ik(b1,*,*)[0]"
    # sample-pose certifies Supported, which On (derived) reads: its placeholders keep inputs.
    pose = h.placeholder("sample-pose", ("b1", "blue"), 0)
    assert pose == "#sample-pose(b1,blue)[0]"
    assert h.placeholder("sample-pose", ("b1", "#o7"), 0) == "#sample-pose(b1,*)[0]"
    # Grasps and confs feed no axiom or goal: one placeholder per stream output.
    grasp = h.placeholder("sample-grasp", ("b1",), 0)
    assert grasp == "#sample-grasp()[0]"
    assert ("atpose", ("b1", pose)) in h.fact_ids
    assert ("holding", ("b1", grasp)) in h.fact_ids
    # Reachability grounding: no fact over a pose sampled for b1 but held by b2.
    assert ("atpose", ("b2", pose)) not in h.fact_ids
    assert ("on", ("b2", "blue")) in h.fact_ids
    # Stream facts are optimistically true in every state, not relaxed facts.
    assert not any(f[0] in ("kin", "cfree", "pose") for f in h.fact_ids)


def test_state_maps_to_placeholders_through_the_space():
    space = SkeletonSpace(make_problem(2), heuristic="hadd")
    pick = _path(space, ["(pick b1"])
    on_blue = next(c for c in space.children(pick) if c.action.args[-1] == "blue")
    grasp, pose = pick.action.args[2], on_blue.action.args[1]
    assert space.object_origin[grasp] == "#sample-grasp()[0]"
    assert space.object_origin[pose] == "#sample-pose(b1,blue)[0]"


@pytest.mark.parametrize("name", ["hadd", "hmax", "hff"])
def test_heuristic_is_memoised_per_state_key(name):
    space = SkeletonSpace(make_problem(2), heuristic=name)
    a = _path(space, ["(unlock b2)", "(sweep blue)", "(pick b1"])
    b = _path(space, ["(sweep blue)", "(unlock b2)", "(pick b1"])
    assert space.heuristic(a) == space.heuristic(b) == 1.0
    assert len(space._h_cache) == 1


def test_compiled_grounding_builds_the_same_relaxed_task(monkeypatch):
    import lazytamp.planner.lazy.optimistic as optimistic

    problem = make_problem(3, weldable=("b1",), goal=And((atom("on", "b1", "blue"),)))
    compiled = OptimisticHeuristic(problem, "hadd")
    monkeypatch.setattr(optimistic, "compile_join", lambda node: None)  # solve everywhere
    generic = OptimisticHeuristic(problem, "hadd")
    assert compiled.fact_ids == generic.fact_ids
    assert compiled.task.operators == generic.task.operators
