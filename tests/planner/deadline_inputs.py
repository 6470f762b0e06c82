"""Inputs made to be slow in one phase of a run, for the deadline tests: a PDDL problem text of
megabytes (parsing), a domain whose grounding explodes (grounding; n^3 instances of ``tri``), a
task whose root has thousands of children (search: h on each)."""

from __future__ import annotations

TRI_DOMAIN = """
(define (domain tri)
  (:requirements :strips)
  (:predicates (item ?x) (link ?x ?y) (done ?a ?b ?c) (goal))
  (:action tri
    :parameters (?a ?b ?c)
    :precondition (and (item ?a) (item ?b) (item ?c))
    :effect (done ?a ?b ?c))
  (:action finish
    :parameters (?x)
    :precondition (and (done ?x ?x ?x) (link ?x ?x))
    :effect (goal)))
"""


def tri_problem(items: int, links: int = 0) -> str:
    """``items`` objects that ``tri`` may combine (items^3 ground actions), and a chain of
    ``links`` facts besides (only text to read: ``finish`` needs a link no chain holds)."""
    n = max(items, links + 1)
    objects = " ".join(f"i{k}" for k in range(n))
    init = " ".join(f"(item i{k})" for k in range(items))
    chain = " ".join(f"(link i{k} i{k + 1})" for k in range(links))
    return (
        f"(define (problem p) (:domain tri) (:objects {objects})\n"
        f"  (:init {init}\n {chain})\n  (:goal (goal)))"
    )
