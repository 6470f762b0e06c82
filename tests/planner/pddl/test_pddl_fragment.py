"""Hand-written domains exercising every supported requirement, asserting the model produced."""

from __future__ import annotations

import pytest

from lazytamp.planner.pddl import PDDLError, parse_domain, parse_problem
from lazytamp.planner.pddl.model import (
    TRUE,
    And,
    Atom,
    EffectLiteral,
    Exists,
    Forall,
    FunctionTerm,
    Imply,
    Not,
    NumericConstant,
    Or,
    Parameter,
    type_members,
)

FULL_DOMAIN = """
; A domain using the whole supported fragment.
(define (domain Workshop)
  (:requirements :strips :typing :negative-preconditions :equality
                 :disjunctive-preconditions :existential-preconditions
                 :universal-preconditions :quantified-preconditions
                 :conditional-effects :derived-predicates :action-costs)
  (:types robot tool - object
          hammer wrench - tool
          room)
  (:constants Base - room  Rover - robot)
  (:predicates (at ?r - robot ?x - room)
               (has ?r - robot ?t - tool)
               (in ?t - tool ?x - room)
               (connected ?a ?b - room)
               (ready ?r - robot)
               (clean ?x - (either room tool))
               (done))
  (:functions (total-cost) - number
              (distance ?a ?b - room) - number)
  (:derived (ready ?r - robot)
    (and (exists (?t - tool) (has ?r ?t))
         (forall (?w - wrench) (imply (in ?w Base) (has ?r ?w)))))
  (:action MOVE
    :parameters (?r - robot ?from ?to - room)
    :precondition (and (at ?r ?from) (or (connected ?from ?to) (connected ?to ?from))
                       (not (= ?from ?to)))
    :effect (and (at ?r ?to) (not (at ?r ?from))
                 (increase (total-cost) (distance ?from ?to))))
  (:action pick
    :parameters (?r - robot ?t - tool ?x - room)
    :precondition (and (at ?r ?x) (in ?t ?x))
    :effect (and (has ?r ?t) (not (in ?t ?x))
                 (forall (?o - tool)
                   (when (and (in ?o ?x) (not (= ?o ?t))) (clean ?o)))
                 (increase (total-cost) 5)))
  (:action finish
    :parameters ()
    :precondition (ready Rover)
    :effect (done))
  (:action noop)
)
"""

FULL_PROBLEM = """
(define (problem ws1)
  (:domain workshop)
  (:objects r1 - robot  h1 - hammer  w1 w2 - wrench  kitchen - room)
  (:init (at r1 kitchen) (connected kitchen base) (in h1 kitchen) (in w1 base)
         (not (done))
         (= (total-cost) 0) (= (distance kitchen base) 3) (= (distance base kitchen) 4.5))
  (:goal (and (done) (forall (?w - wrench) (has rover ?w)) (not (at r1 base))))
  (:metric minimize (total-cost)))
"""


@pytest.fixture(scope="module")
def domain():
    return parse_domain(FULL_DOMAIN, "workshop.pddl")


def test_header_types_constants(domain) -> None:
    assert domain.name == "workshop"
    assert domain.source == "workshop.pddl"
    assert ":derived-predicates" in domain.requirements and len(domain.requirements) == 11
    assert domain.types == {
        "object": None,
        "robot": "object",
        "tool": "object",
        "hammer": "tool",
        "wrench": "tool",
        "room": "object",
    }
    assert domain.constants == {"base": "room", "rover": "robot"}
    assert domain.is_subtype("hammer", "tool") and not domain.is_subtype("tool", "hammer")
    assert domain.is_subtype("wrench", "(either room tool)")


def test_predicates_and_either(domain) -> None:
    assert domain.predicates["connected"].parameters == (
        Parameter("?a", "room"),
        Parameter("?b", "room"),
    )
    clean = domain.predicates["clean"].parameters[0]
    assert clean.type == "(either room tool)"
    assert type_members(clean.type) == ("room", "tool")
    assert domain.predicates["done"].arity == 0
    assert set(domain.functions) == {"total-cost", "distance"}
    assert len(domain.functions["distance"].parameters) == 2


def test_derived_predicate(domain) -> None:
    (axiom,) = domain.axioms
    assert axiom.predicate == "ready"
    assert axiom.parameters == (Parameter("?r", "robot"),)
    assert axiom.condition == And(
        (
            Exists((Parameter("?t", "tool"),), Atom("has", ("?r", "?t"))),
            Forall(
                (Parameter("?w", "wrench"),),
                Imply(Atom("in", ("?w", "base")), Atom("has", ("?r", "?w"))),
            ),
        )
    )
    assert domain.derived_predicates == {"ready"}
    assert "ready" not in domain.fluent_predicates


def test_move_action(domain) -> None:
    move = domain.action("move")
    assert [p.name for p in move.parameters] == ["?r", "?from", "?to"]
    assert move.precondition == And(
        (
            Atom("at", ("?r", "?from")),
            Or((Atom("connected", ("?from", "?to")), Atom("connected", ("?to", "?from")))),
            Not(Atom("=", ("?from", "?to"))),
        )
    )
    assert move.effects == (
        EffectLiteral(Atom("at", ("?r", "?to"))),
        EffectLiteral(Atom("at", ("?r", "?from")), negated=True),
    )
    assert move.cost == FunctionTerm("distance", ("?from", "?to"))


def test_conditional_universal_effect(domain) -> None:
    pick = domain.action("pick")
    assert pick.cost == NumericConstant(5.0)
    cond = pick.effects[2]
    assert cond.atom == Atom("clean", ("?o",))
    assert cond.parameters == (Parameter("?o", "tool"),)
    assert cond.condition == And((Atom("in", ("?o", "?x")), Not(Atom("=", ("?o", "?t")))))
    assert pick.effects[0].condition == TRUE and pick.effects[0].parameters == ()


def test_constant_in_precondition_and_empty_action(domain) -> None:
    assert domain.action("finish").precondition == Atom("ready", ("rover",))
    assert domain.action("finish").cost is None
    noop = domain.action("noop")
    assert noop.parameters == () and noop.precondition == TRUE and noop.effects == ()


def test_locations_recorded(domain) -> None:
    move = domain.action("move")
    assert (move.loc.line, move.loc.col) == (24, 12)
    assert move.precondition.parts[0].loc.line == 26
    assert move.parameters[1].loc.col == 29


def test_problem_model(domain) -> None:
    problem = parse_problem(FULL_PROBLEM, "ws1.pddl", domain)
    assert problem.name == "ws1" and problem.domain_name == "workshop"
    assert problem.objects == {
        "r1": "robot",
        "h1": "hammer",
        "w1": "wrench",
        "w2": "wrench",
        "kitchen": "room",
    }
    assert problem.init == {
        Atom("at", ("r1", "kitchen")),
        Atom("connected", ("kitchen", "base")),
        Atom("in", ("h1", "kitchen")),
        Atom("in", ("w1", "base")),
    }
    assert problem.init_numeric == {
        ("total-cost", ()): 0.0,
        ("distance", ("kitchen", "base")): 3.0,
        ("distance", ("base", "kitchen")): 4.5,
    }
    assert problem.metric == "minimize (total-cost)"
    assert problem.goal == And(
        (
            Atom("done", ()),
            Forall((Parameter("?w", "wrench"),), Atom("has", ("rover", "?w"))),
            Not(Atom("at", ("r1", "base"))),
        )
    )
    assert domain.objects_of_type(problem.objects, "tool") == ["h1", "w1", "w2"]
    assert domain.objects_of_type(problem.objects, "room") == ["base", "kitchen"]


def test_problem_without_domain_is_syntax_only() -> None:
    problem = parse_problem(FULL_PROBLEM)
    assert problem.objects["h1"] == "hammer"
    assert Atom("in", ("w1", "base")) in problem.init


def test_untyped_strips_and_adl() -> None:
    d = parse_domain(
        """(define (domain d) (:requirements :adl)
             (:predicates (p ?x) (q))
             (:action a :parameters (?x ?y) :precondition (and (p ?x) (not (p ?y)))
                        :effect (when (q) (and (p ?y) (not (p ?x))))))"""
    )
    a = d.action("a")
    assert a.parameters == (Parameter("?x"), Parameter("?y"))
    assert a.effects == (
        EffectLiteral(Atom("p", ("?y",)), False, Atom("q", ())),
        EffectLiteral(Atom("p", ("?x",)), True, Atom("q", ())),
    )


def test_nested_when_and_forall_flatten() -> None:
    d = parse_domain(
        """(define (domain d) (:predicates (p ?x) (q ?x ?y) (r))
             (:action a :effect (forall (?x) (when (p ?x)
                    (forall (?y) (when (r) (q ?x ?y)))))))"""
    )
    (eff,) = d.action("a").effects
    assert eff.parameters == (Parameter("?x"), Parameter("?y"))
    assert eff.condition == And((Atom("p", ("?x",)), Atom("r", ())))


def test_undeclared_parent_type_is_implicit_object() -> None:
    d = parse_domain("(define (domain d) (:types a b - thing) (:predicates (p ?x - thing)))")
    assert d.types["thing"] == "object" and d.types["a"] == "thing"


def test_unsupported_requirement_is_error() -> None:
    with pytest.raises(PDDLError, match="unsupported requirement ':durative-actions'"):
        parse_domain("(define (domain d) (:requirements :strips :durative-actions))")
