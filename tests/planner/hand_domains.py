"""Small hand-made PDDL domains with known (optimal) plans, shared by the classical tests."""

from __future__ import annotations

from lazytamp.planner.pddl import parse_domain, parse_problem

# Blocks with derived clear / above: negation of a quantifier in an axiom body (stratum 1
# over stratum 0) and a recursive positive axiom.
DERIVED_DOMAIN = """
(define (domain dblocks)
  (:requirements :strips :typing :negative-preconditions :derived-predicates
                 :existential-preconditions :disjunctive-preconditions)
  (:types block)
  (:predicates (on ?x - block ?y - block) (ontable ?x - block) (holding ?x - block)
               (handempty) (clear ?x - block) (above ?x - block ?y - block))
  (:derived (clear ?x - block) (and (not (holding ?x)) (not (exists (?y - block) (on ?y ?x)))))
  (:derived (above ?x - block ?y - block)
     (or (on ?x ?y) (exists (?z - block) (and (on ?x ?z) (above ?z ?y)))))
  (:action pickup :parameters (?x - block)
     :precondition (and (clear ?x) (ontable ?x) (handempty))
     :effect (and (holding ?x) (not (ontable ?x)) (not (handempty))))
  (:action putdown :parameters (?x - block)
     :precondition (holding ?x)
     :effect (and (ontable ?x) (handempty) (not (holding ?x))))
  (:action stack :parameters (?x - block ?y - block)
     :precondition (and (holding ?x) (clear ?y))
     :effect (and (on ?x ?y) (handempty) (not (holding ?x))))
  (:action unstack :parameters (?x - block ?y - block)
     :precondition (and (on ?x ?y) (clear ?x) (handempty))
     :effect (and (holding ?x) (not (on ?x ?y)) (not (handempty)))))
"""

# goal: a above c and b not above a; b starts on a. Optimal (4 steps):
# (unstack b a) (stack b c) (pickup a) (stack a b), or via putdown b and (stack a c).
DERIVED_PROBLEM = """
(define (problem dp) (:domain dblocks)
  (:objects a b c - block)
  (:init (ontable a) (on b a) (ontable c) (handempty))
  (:goal (and (above a c) (not (above b a)))))
"""

# Briefcase world: conditional effects under forall (objects in the case move with it).
BRIEFCASE_DOMAIN = """
(define (domain briefcase)
  (:requirements :strips :typing :conditional-effects :universal-preconditions
                 :negative-preconditions :equality)
  (:types location portable)
  (:predicates (at-b ?l - location) (at ?o - portable ?l - location) (in ?o - portable))
  (:action move :parameters (?from - location ?to - location)
     :precondition (and (at-b ?from) (not (= ?from ?to)))
     :effect (and (at-b ?to) (not (at-b ?from))
                  (forall (?o - portable)
                     (when (in ?o) (and (at ?o ?to) (not (at ?o ?from)))))))
  (:action put-in :parameters (?o - portable ?l - location)
     :precondition (and (at ?o ?l) (at-b ?l) (not (in ?o)))
     :effect (in ?o))
  (:action take-out :parameters (?o - portable)
     :precondition (in ?o)
     :effect (not (in ?o))))
"""

# two objects from home to office: put-in d1, put-in d2, move, (goal needs them out)
BRIEFCASE_PROBLEM = """
(define (problem bp) (:domain briefcase)
  (:objects home office - location d1 d2 - portable)
  (:init (at-b home) (at d1 home) (at d2 home))
  (:goal (and (at d1 office) (at d2 office) (at-b home)
              (forall (?o - portable) (not (in ?o))))))
"""
# optimal: put-in d1, put-in d2, move home office, take-out d1, take-out d2, move office home = 6

# Action costs: the direct road is expensive, the detour cheap.
ROADS_DOMAIN = """
(define (domain roads)
  (:requirements :strips :typing :action-costs)
  (:types place)
  (:predicates (at ?p - place) (road ?a - place ?b - place))
  (:functions (total-cost) - number (len ?a - place ?b - place) - number)
  (:action drive :parameters (?a - place ?b - place)
     :precondition (and (at ?a) (road ?a ?b))
     :effect (and (at ?b) (not (at ?a)) (increase (total-cost) (len ?a ?b)))))
"""

ROADS_PROBLEM = """
(define (problem rp) (:domain roads)
  (:objects s x y t - place)
  (:init (at s) (road s t) (road s x) (road x y) (road y t)
         (= (len s t) 10) (= (len s x) 2) (= (len x y) 2) (= (len y t) 3) (= (total-cost) 0))
  (:goal (at t))
  (:metric minimize (total-cost)))
"""
# optimal cost 7 via x, y (3 steps); the direct road costs 10

# Quantified / disjunctive / implied preconditions.
QUANT_DOMAIN = """
(define (domain lamps)
  (:requirements :strips :typing :negative-preconditions :disjunctive-preconditions
                 :existential-preconditions :universal-preconditions :equality)
  (:types lamp)
  (:predicates (on ?l - lamp) (broken ?l - lamp) (done) (key ?l - lamp))
  (:action switch-on :parameters (?l - lamp)
     :precondition (and (not (on ?l)) (imply (broken ?l) (exists (?k - lamp) (key ?k))))
     :effect (on ?l))
  (:action finish :parameters ()
     :precondition (and (forall (?l - lamp) (or (on ?l) (broken ?l)))
                        (exists (?l - lamp) (and (on ?l) (broken ?l))))
     :effect (done)))
"""

QUANT_PROBLEM = """
(define (problem lp) (:domain lamps)
  (:objects l1 l2 l3 - lamp)
  (:init (broken l2) (key l3))
  (:goal (done)))
"""
# finish needs every lamp on or broken and some broken lamp on (switching on the broken
# l2 is allowed because a key exists): switch-on l1, l2, l3 and finish.
# Optimal length 4.


def load(domain_text: str, problem_text: str):
    d = parse_domain(domain_text, "hand-domain.pddl")
    return d, parse_problem(problem_text, "hand-problem.pddl", d)
