"""Heuristics on the delete relaxation (lazytamp.planner.heuristics.relaxed): hand-computed values."""

from __future__ import annotations

import math
import random

import pytest

from lazytamp.planner.classical.grounding import ground
from lazytamp.planner.classical.state import facts_of
from lazytamp.planner.classical.successors import Successors
from lazytamp.planner.heuristics.relaxed import (
    RelaxedOperator,
    RelaxedTask,
    make_heuristic,
    make_state_heuristic,
    relaxed_task_of,
)
from tests.planner.hand_domains import (
    BRIEFCASE_DOMAIN,
    BRIEFCASE_PROBLEM,
    DERIVED_DOMAIN,
    DERIVED_PROBLEM,
    load,
)

# facts 0..5; from {0}:
#   o0: 0 -> 1 (cost 1)      o1: 1 -> 2 (cost 2)      o2: 0 -> 3 (cost 5)
#   o3: 1, 2 -> 3 (cost 1)   o4: () -> 4 (cost 3)     o5: 3, 4 -> 5 (cost 0)
# costs: h(1)=1, h(2)=3, h(3)=min(5, 1+3+1=5)=5, h(4)=3, h(5)=5+3=8 (add) / max(5,3)=5
TASK = RelaxedTask(
    6,
    [
        RelaxedOperator((0,), (1,), 1),
        RelaxedOperator((1,), (2,), 2),
        RelaxedOperator((0,), (3,), 5),
        RelaxedOperator((1, 2), (3,), 1),
        RelaxedOperator((), (4,), 3),
        RelaxedOperator((3, 4), (5,), 0),
    ],
    (2, 5),
)


def test_h_add_sums_goal_costs():
    # h(2) + h(5) = 3 + 8
    assert make_heuristic("hadd", TASK)([0]) == 11


def test_h_max_takes_the_costliest_goal():
    # h_max: h(1)=1, h(2)=3, h(3)=min(5, max(1,3)+1=4)=4, h(4)=3, h(5)=max(4,3)=4; goal max(3,4)
    assert make_heuristic("hmax", TASK)([0]) == 4


def test_h_ff_counts_each_operator_of_the_relaxed_plan_once():
    # best supporters under h_add: 2 <- o1 <- 1 <- o0; 5 <- o5 <- {3 <- o2 (5, tie with o3:
    # first found wins), 4 <- o4}: relaxed plan {o0, o1, o2, o4, o5} = 1 + 2 + 5 + 3 + 0
    assert make_heuristic("hff", TASK)([0]) == 11
    # from {0, 1, 2} o3 is cheaper (cost 1) than o2 for fact 3
    assert make_heuristic("hff", TASK)([0, 1, 2]) == 1 + 3 + 0
    assert make_heuristic("hadd", TASK)([0, 1, 2]) == 0 + 4


def test_h_ff_counts_an_operator_split_into_conditional_parts_once():
    task = RelaxedTask(
        3,
        [RelaxedOperator((0,), (1,), 4, origin=7), RelaxedOperator((0,), (2,), 4, origin=7)],
        (1, 2),
    )
    assert make_heuristic("hff", task)([0]) == 4
    assert make_heuristic("hadd", task)([0]) == 8


def test_goal_count_and_goal_in_state():
    assert make_heuristic("goalcount", TASK)([0]) == 2
    assert make_heuristic("goalcount", TASK)([2]) == 1
    for name in ("hadd", "hmax", "hff"):
        assert make_heuristic(name, TASK)([2, 5]) == 0


def test_dead_ends_are_infinite():
    dead = RelaxedTask(3, [RelaxedOperator((1,), (2,), 1)], (2,))
    for name in ("hadd", "hmax", "hff"):
        assert make_heuristic(name, dead)([0]) == math.inf
    assert make_heuristic("hadd", dead)([1]) == 1


def test_unknown_heuristic_name():
    with pytest.raises(ValueError, match="unknown heuristic 'hblind'"):
        make_heuristic("hblind", TASK)


def test_derived_predicates_are_zero_cost_relaxed_operators():
    task = ground(*load(DERIVED_DOMAIN, DERIVED_PROBLEM))
    relaxed = relaxed_task_of(task)
    axiom_ops = relaxed.operators[-len(task.axioms) :]
    assert all(o.cost == 0 for o in axiom_ops)
    assert len(relaxed.operators) == len(task.operators) + len(task.axioms)


@pytest.mark.parametrize(
    "texts", [(DERIVED_DOMAIN, DERIVED_PROBLEM), (BRIEFCASE_DOMAIN, BRIEFCASE_PROBLEM)]
)
@pytest.mark.parametrize("name", ["hadd", "hmax", "hff", "goalcount"])
def test_state_entry_point_agrees_with_the_generic_interface(texts, name):
    task = ground(*load(*texts))
    succ = Successors(task)
    on_state = make_state_heuristic(name, task)
    generic = make_heuristic(name, relaxed_task_of(task))
    rng = random.Random(0)
    s = succ.initial_state
    for _ in range(60):
        if name != "goalcount" or not task.goal_neg:
            assert on_state(s) == generic(facts_of(s))
        ops = succ.generator.applicable(s)
        s = succ.apply(s, rng.choice(ops)) if ops else succ.initial_state


def test_conditional_effects_relax_into_separate_operators():
    task = ground(*load(BRIEFCASE_DOMAIN, BRIEFCASE_PROBLEM))
    h = make_state_heuristic("hadd", task)
    succ = Successors(task)
    # goal facts (at d1 office), (at d2 office), (at-b home): h_add counts
    # put-in (1) + move (1) per object, at-b home holds: 2 + 2 + 0
    assert h(succ.initial_state) == 4


def test_fact_ids_out_of_range_are_refused():
    with pytest.raises(ValueError, match="fact id 9"):
        make_heuristic("hadd", RelaxedTask(3, [RelaxedOperator((0,), (9,))], (1,)))
    h = make_heuristic("hadd", TASK)
    with pytest.raises(ValueError, match="0..5"):
        h([0, 6])
