"""Feedback costs in the relaxed problem (planner.optimistic.FeedbackCostHeuristic)."""

from __future__ import annotations

import dataclasses

import pytest

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.lazy.optimistic import FeedbackCostHeuristic
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.pddl.model import And
from lazytamp.planner.samplers import from_fn, from_test
from lazytamp.planner.structs import LazyConfig
from tests.planner.pickplace_problem import atom, make_problem


def _child(space, node, text):
    return next(c for c in space.children(node) if str(c.action).startswith(text))


def _blocked_pick(space):
    """The pick of b1 from the root and its collision test against b2 at p2."""
    pick = _child(space, space.root(), "(pick b1")
    test = next(
        i for i in pick.action.streams if i.stream == "test-cfree" and i.inputs[1:] == ("b2", "p2")
    )
    return pick, test


def test_no_feedback_is_the_unit_cost_heuristic():
    space = SkeletonSpace(make_problem(3, locked=()))
    fh = FeedbackCostHeuristic(space, InMemoryFeasibility())
    nodes = [space.root()]
    for n in list(space.children(space.root())):
        nodes.append(n)
        nodes.extend(space.children(n)[:3])
    for n in nodes:
        assert fh(n) == space.heuristic(n)


def test_failed_test_costs_while_the_obstacle_stays():
    space = SkeletonSpace(make_problem(2, locked=()))
    table = InMemoryFeasibility()
    fh = FeedbackCostHeuristic(space, table)
    pick, test = _blocked_pick(space)
    for _ in range(4):
        table.record(test.key, False)  # φ = 1/5: the pick costs 5
    assert fh.register(pick) == 1
    assert fh.register(pick) == 0  # the same entry once
    root = space.root()
    assert space.heuristic(root) == 2.0
    assert fh(root) == 6.0  # pick b1 (5) + place b1 on blue (1)
    # b2 held: it is at no pose, so the test does not apply
    hold_b2 = _child(space, root, "(pick b2")
    assert fh(hold_b2) == 3.0  # place b2, pick b1, place b1 (unit costs)
    # b2 moved to a sampled pose on blue: cleared, the unit-cost value again
    moved = next(c for c in space.children(hold_b2) if c.action.args[-1] == "blue")
    assert fh(moved) == space.heuristic(moved) == 2.0
    # holding b1 at the root's poses: the pick is behind; only the place is left
    assert fh(pick) == 1.0
    # more failures raise the cost (memoised values follow Φ)
    for _ in range(5):
        table.record(test.key, False)
    assert fh(root) == 6.0  # φ is read once per epoch: the same until told Φ changed
    fh.refresh()
    assert fh(root) == 11.0
    assert fh(moved) == 2.0


def test_entry_needs_failures_and_a_cost_capable_heuristic():
    space = SkeletonSpace(make_problem(2, locked=()))
    table = InMemoryFeasibility()
    fh = FeedbackCostHeuristic(space, table)
    pick, test = _blocked_pick(space)
    table.record(test.key, True)
    assert fh.register(pick) == 0  # nothing failed: nothing to charge
    with pytest.raises(ValueError, match="feedback costs"):
        FeedbackCostHeuristic(SkeletonSpace(make_problem(2), heuristic="goalcount"), table)
    with pytest.raises(ValueError, match="heuristic_costs"):
        lazy(make_problem(2), LazyConfig(heuristic_costs="both"))  # type: ignore[arg-type]


def _obstructed(n_blocks: int):
    """b1 must go to blue; every grasp of b1 collides with b2 and b3 at their start poses."""
    problem = make_problem(n_blocks, locked=(), goal=And((atom("on", "b1", "blue"),)))
    stream_map = dict(problem.stream_map)
    stream_map["ik"] = from_fn(lambda b, p, g: (f"q-{b}",))
    stream_map["test-cfree"] = from_test(lambda q, b, p: not (q == "q-b1" and p in ("p2", "p3")))
    return dataclasses.replace(problem, stream_map=stream_map)


def test_lazy_finds_the_obstruction_with_fewer_expansions():
    runs = {
        costs: lazy(_obstructed(6), LazyConfig(heuristic_costs=costs), time_limit=60, seed=0)
        for costs in ("unit", "feedback")
    }
    assert all(r.solved for r in runs.values())
    for r in runs.values():
        moved = [a.args[0] for a in r.plan[:-2]]
        assert {"b2", "b3"} <= set(moved)
    assert runs["feedback"].stats.expansions * 3 < runs["unit"].stats.expansions
