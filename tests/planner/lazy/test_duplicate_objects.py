"""Two samples of one stream on the same inputs inside one skeleton are two objects.

Their CG keys are equal (Section "Computation Graph Keys": identical computation graphs), so Φ
shares its counts between them, but the skeleton's states must keep them apart: otherwise
``q0 -> s#0 -> s#2`` has the state key of ``q0 -> s#0`` and the closed list prunes every path
that needs two samples of the same stream (a roadmap's multi-hop motion).
"""

from __future__ import annotations

import random

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.pddl.model import And, Atom
from lazytamp.planner.pddl.parser import parse_domain, parse_streams
from lazytamp.planner.samplers import from_gen_fn, from_test
from lazytamp.planner.structs import LazyConfig, PDDLStreamProblem

DOMAIN = """(define (domain roadmap)
  (:requirements :strips :equality)
  (:constants q0)
  (:predicates (env ?e) (conf ?q) (at ?q) (motion ?q1 ?q2) (used ?q) (done1) (done2))
  (:action move
    :parameters (?q1 ?q2)
    :precondition (and (conf ?q1) (conf ?q2) (at ?q1) (motion ?q1 ?q2))
    :effect (and (at ?q2) (not (at ?q1))))
  (:action inspect-first
    :parameters (?q)
    :precondition (and (conf ?q) (at ?q) (not (= ?q q0)))
    :effect (and (done1) (used ?q)))
  (:action inspect-second
    :parameters (?q)
    :precondition (and (conf ?q) (at ?q) (done1) (not (used ?q)) (not (= ?q q0)))
    :effect (done2)))
"""

STREAMS = """(define (stream roadmap)
  (:stream sample-conf
    :inputs (?e) :domain (env ?e)
    :outputs (?q) :certified (conf ?q))
  (:stream connect
    :inputs (?q1 ?q2) :domain (and (conf ?q1) (conf ?q2))
    :certified (motion ?q1 ?q2)))
"""


TAG = """  (:action tag
    :parameters (?q)
    :precondition (and (conf ?q) (not (= ?q q0)))
    :effect (used ?q))
  (:action untag
    :parameters (?q)
    :precondition (used ?q)
    :effect (not (used ?q)))
"""


def roadmap_problem(seed: int = 0, extra: str = "") -> PDDLStreamProblem:
    """Inspect two different sampled confs: the plan samples ``sample-conf(env)`` twice.
    ``extra``: more actions for the domain."""
    text = DOMAIN[: DOMAIN.rindex(")")] + extra + ")"
    domain = parse_domain(text, "roadmap.pddl")
    streams = parse_streams(STREAMS, "roadmap-stream.pddl", domain)
    rng = random.Random(seed)

    def sample(env):
        while True:
            yield (round(rng.uniform(0.0, 1.0), 3),)

    stream_map = {
        "sample-conf": from_gen_fn(sample),
        "connect": from_test(lambda a, b: abs(a - b) <= 0.5),
    }
    init = frozenset({Atom("env", ("env",)), Atom("conf", ("q0",)), Atom("at", ("q0",))})
    goal = And((Atom("done1", ()), Atom("done2", ())))
    return PDDLStreamProblem(
        domain, streams, stream_map, init, goal, {"q0": 0.0, "env": "env"}, "roadmap"
    )


def _child(space, node, name):
    return next(c for c in space.children(node) if c.action.name == name)


def test_a_second_sample_of_the_same_stream_is_a_new_state():
    space = SkeletonSpace(roadmap_problem(extra=TAG))
    first = _child(space, space.root(), "tag")  # samples s#a, used(s#a)
    second = _child(space, first, "tag")  # samples s#b, used(s#a), used(s#b)
    (a,) = first.action.streams[0].outputs
    (b,) = second.action.streams[0].outputs
    assert a != b and space.key_of(a) == space.key_of(b)  # one CG key (Φ shares it) ...
    assert space.state_key(second) != space.state_key(first)  # ... two objects of the state


def test_states_equal_up_to_renaming_of_samples_still_merge():
    space = SkeletonSpace(roadmap_problem())
    first = _child(space, space.root(), "move")  # at(s#a)
    second = _child(space, first, "move")  # at(s#b): s#a is no longer mentioned
    assert space.state_key(second) == space.state_key(first)


def test_siblings_binding_different_objects_of_one_cg_key_are_both_kept():
    space = SkeletonSpace(roadmap_problem(extra=TAG))
    a = _child(space, space.root(), "tag")  # samples s#a and tags it
    b = _child(space, a, "tag")  # samples s#b (the same CG key) and tags it
    # "untag" binds each tagged conf: two children, not one
    untagged = sorted(c.action.args for c in space.children(b) if c.action.name == "untag")
    assert untagged == sorted([a.action.args, b.action.args])


def test_roadmap_plan_through_two_samples_is_found_and_valid():
    res = lazy(roadmap_problem(), LazyConfig(), time_limit=10.0, seed=0)
    assert res.status == "solved", res.message
    names = [a.name for a in res.plan]
    assert names == ["move", "inspect-first", "move", "inspect-second"]
    first, second = res.plan[1].values["?q"], res.plan[3].values["?q"]
    assert first != second
    for step in res.plan:
        if step.name == "move":
            assert abs(step.values["?q1"] - step.values["?q2"]) <= 0.5
