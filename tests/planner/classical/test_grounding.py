"""Grounding (lazytamp.planner.classical.grounding): reachability pruning, static predicates, normalisation, costs."""

from __future__ import annotations

import pytest

from lazytamp.planner.classical.grounding import ground
from lazytamp.planner.pddl import PDDLError, parse_domain, parse_problem
from tests.planner.hand_domains import (
    BRIEFCASE_DOMAIN,
    BRIEFCASE_PROBLEM,
    DERIVED_DOMAIN,
    DERIVED_PROBLEM,
    QUANT_DOMAIN,
    QUANT_PROBLEM,
    ROADS_DOMAIN,
    ROADS_PROBLEM,
    load,
)


def ops_named(task, action):
    return [o for o in task.operators if o.action == action]


def names(task, ids):
    return sorted(str(task.facts[i]) for i in ids)


CHAIN_DOMAIN = """
(define (domain chain)
  (:requirements :strips :typing)
  (:types node)
  (:predicates (at ?n - node) (edge ?a - node ?b - node) (visited ?n - node))
  (:action go :parameters (?a - node ?b - node)
     :precondition (and (at ?a) (edge ?a ?b))
     :effect (and (at ?b) (visited ?b) (not (at ?a)))))
"""

CHAIN_PROBLEM = """
(define (problem cp) (:domain chain)
  (:objects n1 n2 n3 n4 n5 - node)
  (:init (at n1) (edge n1 n2) (edge n2 n3) (edge n4 n5))
  (:goal (at n3)))
"""


def test_reachability_prunes_unreachable_actions_and_static_facts():
    d, p = load(CHAIN_DOMAIN, CHAIN_PROBLEM)
    task = ground(d, p)
    # the full cross product would be 25 operators; only edges from reachable places remain
    assert sorted(o.name for o in task.operators) == ["(go n1 n2)", "(go n2 n3)"]
    # static predicate 'edge' is evaluated away: not a state fact, not in preconditions
    assert all(f.predicate != "edge" for f in task.facts)
    go12 = next(o for o in task.operators if o.name == "(go n1 n2)")
    assert names(task, go12.pre) == ["(at n1)"]
    assert names(task, go12.add) == ["(at n2)", "(visited n2)"]
    assert names(task, go12.delete) == ["(at n1)"]
    # (at n4), (at n5) are unreachable and get no fact id
    assert {str(f) for f in task.facts} == {
        "(at n1)",
        "(at n2)",
        "(at n3)",
        "(visited n2)",
        "(visited n3)",
    }
    assert names(task, task.init) == ["(at n1)"]
    assert names(task, task.goal) == ["(at n3)"]


def test_types_equality_negative_preconditions_and_conditional_effects():
    d, p = load(BRIEFCASE_DOMAIN, BRIEFCASE_PROBLEM)
    task = ground(d, p)
    moves = ops_named(task, "move")
    # (not (= ?from ?to)) removes the self-loops; ?o ranges over portables only
    assert sorted(o.name for o in moves) == ["(move home office)", "(move office home)"]
    m = next(o for o in moves if o.name == "(move home office)")
    assert len(m.cond_effects) == 2  # one per portable, add and delete together
    for ce in m.cond_effects:
        (obj,) = {task.facts[i].args[0] for i in ce.cond}
        assert names(task, ce.cond) == [f"(in {obj})"]
        assert names(task, ce.add) == [f"(at {obj} office)"]
        assert names(task, ce.delete) == [f"(at {obj} home)"]
    put = ops_named(task, "put-in")
    assert len(put) == 4  # 2 objects x 2 locations, all reachable
    p1 = next(o for o in put if o.name == "(put-in d1 home)")
    assert names(task, p1.pre_neg) == ["(in d1)"]
    # the goal's forall expands into negative goals over both portables
    assert names(task, task.goal_neg) == ["(in d1)", "(in d2)"]


def test_disjunction_gives_one_operator_per_disjunct_with_the_same_name():
    dom = """
    (define (domain disj) (:requirements :strips :disjunctive-preconditions)
      (:predicates (a) (b) (c))
      (:action make-c :parameters () :precondition (or (a) (b)) :effect (c))
      (:action make-b :parameters () :precondition (a) :effect (and (b) (not (a)))))
    """
    prob = "(define (problem q) (:domain disj) (:init (a)) (:goal (c)))"
    task = ground(*load(dom, prob))
    made = ops_named(task, "make-c")
    assert [o.name for o in made] == ["(make-c)", "(make-c)"]
    assert sorted(names(task, o.pre)[0] for o in made) == ["(a)", "(b)"]


def test_imply_exists_and_forall_preconditions():
    task = ground(*load(QUANT_DOMAIN, QUANT_PROBLEM))
    on = ops_named(task, "switch-on")
    # imply (broken l) (exists key): l1, l3 by the first disjunct, l2 via the key l3;
    # duplicates from the two disjuncts collapse into one operator each
    assert sorted(o.name for o in on) == ["(switch-on l1)", "(switch-on l2)", "(switch-on l3)"]
    (finish,) = ops_named(task, "finish")
    # forall over lamps with (broken l2) static true: on l1, on l3; exists: on l2 (broken)
    assert names(task, finish.pre) == ["(on l1)", "(on l2)", "(on l3)"]


def test_action_costs_from_numeric_init_and_unit_costs_without_metric():
    task = ground(*load(ROADS_DOMAIN, ROADS_PROBLEM))
    costs = {o.name: o.cost for o in task.operators}
    assert costs == {"(drive s t)": 10, "(drive s x)": 2, "(drive x y)": 2, "(drive y t)": 3}
    no_metric = ROADS_PROBLEM.replace("(:metric minimize (total-cost))", "")
    task = ground(*load(ROADS_DOMAIN, no_metric))
    assert {o.cost for o in task.operators} == {1.0}


def test_derived_predicates_are_grounded_as_stratified_axioms():
    task = ground(*load(DERIVED_DOMAIN, DERIVED_PROBLEM))
    heads = {task.facts[ax.head].predicate for ax in task.axioms}
    assert heads == {"clear", "above"}
    strata = {task.facts[ax.head].predicate: ax.stratum for ax in task.axioms}
    # above is positive only; clear negates basic predicates only
    assert strata == {"above": 0, "clear": 0}
    assert {task.facts[i].predicate for i in task.derived} == {"clear", "above"}
    # a conjunction of literals stays a plain goal, the negative one on a derived fact
    assert names(task, task.goal) == ["(above a c)"]
    assert names(task, task.goal_neg) == ["(above b a)"]
    # the recursive axiom: above a c via some z
    chained = [ax for ax in task.axioms if str(task.facts[ax.head]) == "(above a c)"]
    bodies = [names(task, ax.pos) for ax in chained]
    assert ["(above b c)", "(on a b)"] in bodies and ["(on a c)"] in bodies


def test_complex_goal_becomes_a_goal_axiom_in_a_higher_stratum():
    prob = DERIVED_PROBLEM.replace(
        "(:goal (and (above a c) (not (above b a))))",
        "(:goal (or (above a c) (not (clear b))))",
    )
    task = ground(*load(DERIVED_DOMAIN, prob))
    assert names(task, task.goal) == ["(__goal)"]
    goal_rules = [ax for ax in task.axioms if str(task.facts[ax.head]) == "(__goal)"]
    assert len(goal_rules) == 2
    assert min(ax.stratum for ax in goal_rules) > max(
        ax.stratum for ax in task.axioms if ax not in goal_rules
    )


def test_negation_cycle_through_derived_predicates_is_an_error():
    dom = """
    (define (domain cyc) (:requirements :strips :derived-predicates :negative-preconditions)
      (:predicates (p) (q) (r))
      (:derived (p) (not (q)))
      (:derived (q) (not (p)))
      (:action a :parameters () :precondition (p) :effect (r)))
    """
    d = parse_domain(dom, "cyc.pddl")
    prob = parse_problem("(define (problem c) (:domain cyc) (:init) (:goal (r)))", "c.pddl", d)
    with pytest.raises(PDDLError, match="not stratifiable"):
        ground(d, prob)


def test_exists_variables_are_extra_parameters_not_in_the_name():
    dom = """
    (define (domain ex) (:requirements :strips :typing :existential-preconditions)
      (:types t)
      (:predicates (ok ?x - t) (done))
      (:action finish :parameters () :precondition (exists (?x - t) (ok ?x)) :effect (done)))
    """
    prob = """(define (problem e) (:domain ex) (:objects a b c - t)
      (:init (ok a) (ok c)) (:goal (done)))"""
    task = ground(*load(dom, prob))
    # (ok ?x) is static: both witnesses a and c give the same ground operator
    assert [o.name for o in task.operators] == ["(finish)"]
    assert task.operators[0].pre == ()


def test_either_types_constants_and_subtypes():
    dom = """
    (define (domain zoo) (:requirements :strips :typing)
      (:types animal - object cat dog - animal bird - object)
      (:constants keeper - object)
      (:predicates (fed ?x - object) (hungry ?x - object))
      (:action feed :parameters (?x - (either cat bird))
         :precondition (and (hungry ?x) (hungry keeper))
         :effect (and (fed ?x) (not (hungry ?x)))))
    """
    prob = """(define (problem z) (:domain zoo) (:objects tom - cat rex - dog tweety - bird)
      (:init (hungry tom) (hungry rex) (hungry tweety) (hungry keeper))
      (:goal (and (fed tom) (fed tweety))))"""
    task = ground(*load(dom, prob))
    assert sorted(o.name for o in task.operators) == ["(feed tom)", "(feed tweety)"]
    # the domain constant is an object of the universe; hungry is fluent, so it stays a fact
    assert "(hungry keeper)" in names(task, task.operators[0].pre)


def test_missing_and_negative_action_costs_are_errors():
    missing = ROADS_PROBLEM.replace("(= (len y t) 3)", "")
    with pytest.raises(PDDLError, match=r"no value for \(len y t\)"):
        ground(*load(ROADS_DOMAIN, missing))
    negative = ROADS_PROBLEM.replace("(= (len y t) 3)", "(= (len y t) -3)")
    with pytest.raises(PDDLError, match="negative cost"):
        ground(*load(ROADS_DOMAIN, negative))
