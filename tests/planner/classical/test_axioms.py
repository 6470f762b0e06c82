"""Derived predicates (lazytamp.planner.classical.axioms): stratified fixpoint per state."""

from __future__ import annotations

from lazytamp.planner.classical.axioms import AxiomEvaluator
from lazytamp.planner.classical.grounding import GroundAxiom, ground
from lazytamp.planner.classical.state import facts_of, state_from_facts
from lazytamp.planner.classical.successors import Successors
from tests.planner.hand_domains import DERIVED_DOMAIN, DERIVED_PROBLEM, load


def test_recursive_and_negated_derived_facts_in_the_initial_state():
    task = ground(*load(DERIVED_DOMAIN, DERIVED_PROBLEM))
    succ = Successors(task)
    true = {str(task.facts[i]) for i in facts_of(succ.initial_state)}
    derived = {f for f in true if f.startswith(("(clear", "(above"))}
    # b on a, a and c on the table, hand empty
    assert derived == {"(clear b)", "(clear c)", "(above b a)"}


def test_derived_facts_follow_the_state_after_each_step():
    task = ground(*load(DERIVED_DOMAIN, DERIVED_PROBLEM))
    succ = Successors(task)
    by_name = {o.name: o for o in succ.operators}
    s = succ.initial_state
    for step in ["(unstack b a)", "(stack b c)", "(pickup a)", "(stack a b)"]:
        assert by_name[step] in succ.generator.applicable(s), step
        s = succ.apply(s, by_name[step])
    true = {str(task.facts[i]) for i in facts_of(s)}
    assert {"(above a b)", "(above b c)", "(above a c)", "(clear a)"} <= true
    assert "(above b a)" not in true and "(clear b)" not in true and "(clear c)" not in true
    assert succ.is_goal(s)


def test_strata_negation_sees_the_completed_lower_stratum():
    # facts: 0 basic p; 1 = q <- p; 2 = r <- q (stratum 0); 3 = s <- not r (stratum 1);
    # 4 = t <- not q, s (stratum 1): with p true only q, r hold; with p false s, t hold
    axioms = [
        GroundAxiom(1, (0,), (), 0),
        GroundAxiom(2, (1,), (), 0),
        GroundAxiom(3, (), (2,), 1),
        GroundAxiom(4, (3,), (1,), 1),
    ]
    ev = AxiomEvaluator(axioms, [1, 2, 3, 4], 5)
    assert set(facts_of(ev(state_from_facts([0])))) == {0, 1, 2}
    assert set(facts_of(ev(0))) == {3, 4}
    # stale derived bits in the input are recomputed, not kept
    assert set(facts_of(ev(state_from_facts([0, 3, 4])))) == {0, 1, 2}


def test_cyclic_positive_axioms_reach_the_least_fixpoint():
    # 1 <- 2, 2 <- 1, 2 <- 0: with 0 false neither holds (least fixpoint), with 0 both
    axioms = [GroundAxiom(1, (2,), (), 0), GroundAxiom(2, (1,), (), 0), GroundAxiom(2, (0,), (), 0)]
    ev = AxiomEvaluator(axioms, [1, 2], 3)
    assert set(facts_of(ev(0))) == set()
    assert set(facts_of(ev(1))) == {0, 1, 2}
