"""Successor generator and T(s, a) (lazytamp.planner.classical.successors)."""

from __future__ import annotations

import random

import pytest

from lazytamp.planner.classical.grounding import (
    ConditionalEffect,
    GroundOperator,
    GroundTask,
    ground,
)
from lazytamp.planner.classical.state import facts_of, state_from_facts
from lazytamp.planner.classical.successors import Successors
from lazytamp.planner.pddl.model import Atom
from tests.planner.classical.benchmarks import load_benchmark
from tests.planner.hand_domains import (
    BRIEFCASE_DOMAIN,
    BRIEFCASE_PROBLEM,
    DERIVED_DOMAIN,
    DERIVED_PROBLEM,
    QUANT_DOMAIN,
    QUANT_PROBLEM,
    load,
)


def brute_force(succ: Successors, state: int) -> set[str]:
    out = set()
    for o in succ.operators:
        if state & o.pre == o.pre and not state & o.neg:
            out.add(o.name + repr(o.index))
    return out


def random_walk_states(succ: Successors, n: int, seed: int = 0) -> list[int]:
    rng = random.Random(seed)
    states, s = [], succ.initial_state
    for _ in range(n):
        states.append(s)
        ops = succ.generator.applicable(s)
        s = succ.apply(s, rng.choice(ops)) if ops else succ.initial_state
    return states


def check_generator(task: GroundTask, n: int = 200) -> None:
    succ = Successors(task)
    rng = random.Random(1)
    states = random_walk_states(succ, n)
    # plus arbitrary states, where many preconditions are half-satisfied
    states += [rng.getrandbits(task.num_facts) for _ in range(50)]
    for s in states:
        got = [o.name + repr(o.index) for o in succ.generator.applicable(s)]
        assert len(got) == len(set(got))
        assert set(got) == brute_force(succ, s)


@pytest.mark.parametrize(
    "texts",
    [
        (DERIVED_DOMAIN, DERIVED_PROBLEM),
        (BRIEFCASE_DOMAIN, BRIEFCASE_PROBLEM),
        (QUANT_DOMAIN, QUANT_PROBLEM),
    ],
)
def test_generator_matches_a_scan_of_all_operators_on_hand_domains(texts):
    check_generator(ground(*load(*texts)))


@pytest.mark.shared
@pytest.mark.parametrize("name", ["depot/task03", "logistics/task05", "miconic/task08"])
def test_generator_matches_a_scan_of_all_operators_on_benchmarks(name):
    check_generator(ground(*load_benchmark(*name.split("/"))), n=300)


def make_task(operators: list[GroundOperator], num_facts: int, init=()) -> GroundTask:
    facts = [Atom(f"f{i}", ()) for i in range(num_facts)]
    return GroundTask(
        name="t",
        facts=facts,
        fact_index={a: i for i, a in enumerate(facts)},
        init=frozenset(init),
        goal=(),
        goal_neg=(),
        operators=operators,
    )


def test_delete_before_add_and_conditions_on_the_pre_state():
    # op: pre f0; add f1, del f1 (add wins); del f0;
    # when f0 add f2 (f0 true in the pre-state although deleted); when f2 add f3 (f2 false
    # in the pre-state: must not fire); when (not f4) delete f5; when f5 add f5 and del f5
    op = GroundOperator(
        "(op)",
        "op",
        (),
        pre=(0,),
        pre_neg=(),
        add=(1,),
        delete=(1, 0),
        cond_effects=(
            ConditionalEffect((0,), (), (2,), ()),
            ConditionalEffect((2,), (), (3,), ()),
            ConditionalEffect((), (4,), (), (5,)),
            ConditionalEffect((5,), (), (6,), (6,)),
        ),
    )
    task = make_task([op], 7, init=(0, 5))
    succ = Successors(task)
    (o,) = succ.generator.applicable(succ.initial_state)
    s = succ.apply(succ.initial_state, o)
    assert set(facts_of(s)) == {1, 2, 6}


def test_negative_preconditions_filter_operators():
    a = GroundOperator("(a)", "a", (), pre=(0,), pre_neg=(1,), add=(2,), delete=())
    b = GroundOperator("(b)", "b", (), pre=(), pre_neg=(2,), add=(1,), delete=())
    succ = Successors(make_task([a, b], 3))
    names = lambda s: sorted(o.name for o in succ.generator.applicable(s))  # noqa: E731
    assert names(state_from_facts([0])) == ["(a)", "(b)"]
    assert names(state_from_facts([0, 1])) == ["(b)"]
    assert names(state_from_facts([0, 2])) == ["(a)"]
    assert names(state_from_facts([1, 2])) == []
