"""Negated stream-certified atoms as PDDLStream's negated tests (paper, Section "Lazy Stream
Instantiation in Skeleton Search"; ``lazytamp.planner.lazy.negated``): optimistic in search, the
skeleton plans the negated test (its own CG key), refinement evaluates the test and the atom holds
iff the test fails; a negation that turned out false is a failure Φ records, and the search goes
on to the alternative.  The same inside a derived predicate's body, used positively or negated
(PDDLStream's ``Unsafe`` axiom).  What PDDLStream cannot negate is a located ``PDDLError``."""

from __future__ import annotations

import pytest

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.pddl.model import Atom, PDDLError
from lazytamp.planner.pddl.parser import parse_domain, parse_streams
from lazytamp.planner.samplers import from_fn, from_test
from lazytamp.planner.structs import PDDLStreamProblem

PRE = "(and (Door ?d) (not (Locked ?d)))"

DOMAIN = """(define (domain gates)
  (:requirements :strips :negative-preconditions :derived-predicates)
  (:predicates (Door ?d) (Locked ?d) (Obstacle ?o) (Clear ?d ?o) (Through ?d) (Done)
               (Free ?d) (Blocked ?d))
  (:derived (Free ?d) (and (Door ?d) (not (Locked ?d))))
  (:derived (Blocked ?d) (exists (?o) (and (Door ?d) (Obstacle ?o) (not (Clear ?d ?o)))))
  (:action pass
    :parameters (?d)
    :precondition PRE
    :effect (and (Through ?d) (Done))))
"""

STREAMS = """(define (stream gates)
  (:stream test-locked :inputs (?d) :domain (Door ?d) :certified (Locked ?d))
  (:stream test-clear :inputs (?d ?o) :domain (and (Door ?d) (Obstacle ?o))
    :certified (Clear ?d ?o)))
"""


def gates(pre: str, streams: str = STREAMS) -> tuple[PDDLStreamProblem, list[tuple[str, ...]]]:
    """Doors d1 and d2 (d1 first in every join); d1 is locked and its obstacle o1 is not clear
    of it, d2 is neither: only passing d2 reaches the goal (Done)."""
    domain = parse_domain(DOMAIN.replace("PRE", pre), "domain.pddl")
    stream_file = parse_streams(streams, "stream.pddl", domain)
    calls: list[tuple[str, ...]] = []

    def locked(d: str) -> bool:
        calls.append(("locked", d))
        return d == "d1"

    def clear(d: str, o: str) -> bool:
        calls.append(("clear", d, o))
        return d != "d1"

    init = [Atom("door", ("d1",)), Atom("door", ("d2",)), Atom("obstacle", ("o1",))]
    problem = PDDLStreamProblem(
        domain,
        stream_file,
        {"test-locked": from_test(locked), "test-clear": from_test(clear)},
        frozenset(init),
        Atom("done", ()),
        name="gates",
    )
    return problem, calls


def _plan_and_phi(pre: str) -> tuple[list[tuple[str, tuple[str, ...]]], InMemoryFeasibility, list]:
    problem, calls = gates(pre)
    phi = InMemoryFeasibility()
    res = lazy(problem, time_limit=20.0, feasibility=phi)
    assert res.solved, res.message
    return [(a.name, a.args) for a in res.plan], phi, calls


def test_a_negated_precondition_atom_is_a_negated_test_refuted_at_refinement() -> None:
    plan, phi, calls = _plan_and_phi(PRE)
    assert plan == [("pass", ("d2",))]
    # pass(d1) was planned first: its negated test failed (d1 is locked), Φ counts that under
    # the negated instance's own key, and the search went on to d2
    assert ("locked", "d1") in calls
    assert phi.attempts("~test-locked(d1)") >= 1 and phi.successes("~test-locked(d1)") == 0
    assert phi.successes("~test-locked(d2)") == phi.attempts("~test-locked(d2)") == 1
    assert phi.attempts("test-locked(d1)") == 0  # the positive test's key is another one


def test_the_skeleton_records_the_negated_instance_and_h_stays_optimistic() -> None:
    problem, _ = gates(PRE)
    space = SkeletonSpace(problem)
    kids = space.children(space.root())
    assert [k.stream_keys for k in kids] == [("~test-locked(d1)",), ("~test-locked(d2)",)]
    assert [str(i) for k in kids for i in k.action.streams] == [
        "~test-locked(d1)",
        "~test-locked(d2)",
    ]
    assert space.heuristic(space.root()) == 1.0  # one action: the negation costs nothing in h


def test_a_known_fact_makes_the_negated_atom_false() -> None:
    problem, _ = gates(PRE)
    problem.init = problem.init | {Atom("locked", ("d1",))}
    space = SkeletonSpace(problem)
    assert [k.action.args for k in space.children(space.root())] == [("d2",)]


def test_a_negated_atom_in_a_derived_body_used_positively() -> None:
    plan, phi, calls = _plan_and_phi("(Free ?d)")
    assert plan == [("pass", ("d2",))]
    assert phi.attempts("~test-locked(d1)") >= 1 and phi.successes("~test-locked(d1)") == 0
    assert phi.successes("~test-locked(d2)") == 1


def test_a_negated_derived_precondition_over_a_negated_test_needs_the_test_to_succeed() -> None:
    # (not (Blocked ?d)): for every obstacle, (Clear ?d ?o) must hold: the positive test, per
    # obstacle, under its own key; d1's fails at refinement, Φ records it, d2 is passed
    plan, phi, calls = _plan_and_phi("(and (Door ?d) (not (Blocked ?d)))")
    assert plan == [("pass", ("d2",))]
    assert ("clear", "d1", "o1") in calls
    assert phi.attempts("test-clear(d1,o1)") >= 1 and phi.successes("test-clear(d1,o1)") == 0
    assert phi.successes("test-clear(d2,o1)") == 1


def test_what_pddlstream_cannot_negate_is_a_located_error() -> None:
    generator = STREAMS.replace(
        "(:stream test-locked :inputs (?d) :domain (Door ?d) :certified (Locked ?d))",
        "(:stream gen-lock :inputs (?d) :domain (Door ?d) :outputs (?k) :certified (Locked ?d))",
    )
    problem, _ = gates(PRE)
    problem.streams = parse_streams(generator, "stream.pddl", problem.domain)
    problem.stream_map["gen-lock"] = from_fn(lambda d: ("k",))
    with pytest.raises(PDDLError, match=r"domain.pddl:\d+:\d+: .*gen-lock has outputs") as info:
        SkeletonSpace(problem)
    assert "cannot have outputs" in str(info.value)
    # a test whose certified predicate feeds another stream's domain cannot be negated
    problem, _ = gates(PRE)
    sf = parse_streams(
        STREAMS.replace(
            "(Clear ?d ?o)))",
            "(Clear ?d ?o))\n  (:stream use :inputs (?d) :domain (Locked ?d) :outputs (?x)"
            " :certified (Obstacle ?x)))",
        ),
        "stream.pddl",
        problem.domain,
    )
    problem.streams = sf
    with pytest.raises(PDDLError, match="certifies the :domain of use"):
        SkeletonSpace(problem)


def test_the_parser_accepts_negated_certified_atoms_as_pddlstream_writes_them() -> None:
    # discrete_tamp's form: :strips only, a negated derived precondition over an axiom that
    # negates a certified atom, a negated certified precondition atom beside it
    text = DOMAIN.replace(":negative-preconditions :derived-predicates", ":equality")
    pre = "(and (Door ?d) (not (Blocked ?d)) (not (Locked ?d)))"
    domain = parse_domain(text.replace("PRE", pre), "domain.pddl")
    stream_file = parse_streams(STREAMS, "stream.pddl", domain)
    problem, _ = gates(pre)
    problem.domain, problem.streams = domain, stream_file
    space = SkeletonSpace(problem)
    keys = [sorted(k.stream_keys) for k in space.children(space.root())]
    assert keys == [
        ["test-clear(d1,o1)", "~test-locked(d1)"],
        ["test-clear(d2,o1)", "~test-locked(d2)"],
    ]


def test_a_negated_test_over_a_variable_no_positive_atom_binds_is_a_located_error() -> None:
    problem, _ = gates(PRE)
    text = DOMAIN.replace("PRE", "(and (Door ?d) (not (Clear ?d ?o)))").replace(
        ":parameters (?d)", ":parameters (?d ?o)"
    )
    problem.domain = parse_domain(text, "domain.pddl")
    problem.streams = parse_streams(STREAMS, "stream.pddl", problem.domain)
    with pytest.raises(PDDLError, match=r"domain.pddl:\d+:\d+: .*variable\(s\) \?o of the negated"):
        SkeletonSpace(problem)
