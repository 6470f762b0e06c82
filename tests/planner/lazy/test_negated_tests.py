"""Negated stream-certified atoms as PDDLStream's negated tests (paper, Section "Lazy Stream
Instantiation in Skeleton Search"; ``lazytamp.planner.lazy.negated``): optimistic in search, the
skeleton plans the negated test (its own CG key), refinement evaluates the test and the atom holds
iff the test fails; a negation that turned out false is a failure Φ records, and the search goes
on to the alternative.  The same inside a derived predicate's body, used positively or negated
(PDDLStream's ``Unsafe`` axiom).  What PDDLStream cannot negate is a located ``PDDLError``."""

from __future__ import annotations

from typing import Any

import pytest

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.pddl.model import And, Atom, Exists, Not, Parameter, PDDLError
from lazytamp.planner.pddl.parser import parse_domain, parse_streams
from lazytamp.planner.pddlstream import PDDLProblem, solution_of, to_problem
from lazytamp.planner.samplers import from_fn, from_test
from lazytamp.planner.structs import LazyConfig, PDDLStreamProblem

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


# --- several axioms, two negations in one body, the goal, fluent tests --------------------

DOORS = """(define (domain doors)
  (:requirements :strips :negative-preconditions :derived-predicates)
  (:predicates (Door ?d) (Locked ?d) (Jammed ?d) (Broken ?d) (Obstacle ?o) (Clear ?d ?o)
               (Pair ?o ?w) (Wide ?d ?w) (Through ?d) (Done) (Open ?d) (Blocked ?d)
               (Unsafe ?d) (Exposed))
  AXIOMS
  (:action pass
    :parameters (?d)
    :precondition PRE
    :effect (and (Through ?d) (Done))))
"""

DOOR_STREAMS = """(define (stream doors)
  (:stream test-locked :inputs (?d) :domain (Door ?d) :certified (Locked ?d))
  (:stream test-jammed :inputs (?d) :domain (Door ?d) :certified (Jammed ?d))
  (:stream test-clear :inputs (?d ?o) :domain (and (Door ?d) (Obstacle ?o))
    :certified (Clear ?d ?o))
  (:stream test-wide :inputs (?d ?w) :domain (Door ?d) :certified (Wide ?d ?w)))
"""


def doors(
    axioms: str,
    pre: str,
    truth: dict[str, set[tuple[str, ...]]],
    init: list[Atom],
    goal: object = None,
) -> tuple[PDDLStreamProblem, list[tuple[str, ...]]]:
    """Doors d1, d2, d3 (in this order in every join), obstacle o1; ``truth[test]`` the input
    tuples on which a test succeeds (the samplers), ``calls`` the evaluations."""
    domain = parse_domain(DOORS.replace("AXIOMS", axioms).replace("PRE", pre), "domain.pddl")
    stream_file = parse_streams(DOOR_STREAMS, "stream.pddl", domain)
    calls: list[tuple[str, ...]] = []

    def sampler(name: str):  # noqa: ANN202 - a test function of any arity
        def test(*args: str) -> bool:
            calls.append((name, *args))
            return tuple(args) in truth.get(name, set())

        return from_test(test)

    doors_ = [Atom("door", (d,)) for d in ("d1", "d2", "d3")]
    problem = PDDLStreamProblem(
        domain,
        stream_file,
        {s: sampler(s) for s in ("test-locked", "test-jammed", "test-clear", "test-wide")},
        frozenset([*doors_, Atom("obstacle", ("o1",)), *init]),
        goal if goal is not None else Atom("done", ()),
        name="doors",
    )
    return problem, calls


def _solve(problem: PDDLStreamProblem, **config: object):  # noqa: ANN202
    phi = InMemoryFeasibility()
    res = lazy(problem, LazyConfig(**config), time_limit=20.0, feasibility=phi)
    return res, phi


OPEN = """(:derived (Open ?d) (and (Door ?d) (not (Locked ?d))))
  (:derived (Open ?d) (and (Door ?d) (not (Jammed ?d))))"""


def test_a_derived_precondition_of_several_axioms_plans_one_disjunct_per_child() -> None:
    # (Open ?d): not locked, or not jammed; d1 is both, d2 only locked, d3 neither
    truth = {"test-locked": {("d1",), ("d2",)}, "test-jammed": {("d1",)}}
    problem, calls = doors(OPEN, "(Open ?d)", truth, [])
    space = SkeletonSpace(problem)
    # one child per door and disjunct: the first axiom's negated test, then the second's
    assert [k.stream_keys for k in space.children(space.root())] == [
        ("~test-locked(d1)",),
        ("~test-locked(d2)",),
        ("~test-locked(d3)",),
        ("~test-jammed(d1)",),
        ("~test-jammed(d2)",),
        ("~test-jammed(d3)",),
    ]
    problem.goal = And((Atom("done", ()), Not(Atom("through", ("d3",)))))  # d3 is not an option
    res, phi = _solve(problem)
    assert res.solved, res.message
    assert [(a.name, a.args) for a in res.plan] == [("pass", ("d2",))]
    # the plan's door is open by the samplers: d2 is not jammed, the disjunct its skeleton chose
    assert ("test-jammed", "d2") in calls and ("d2",) not in truth["test-jammed"]
    # d1 was planned through both disjuncts; both negations turned out false, each under its key
    for key in ("~test-locked(d1)", "~test-jammed(d1)", "~test-locked(d2)"):
        assert phi.attempts(key) >= 1 and phi.successes(key) == 0, key
    assert phi.successes("~test-jammed(d2)") == 1


def test_a_plain_axiom_beside_a_negating_one_under_not() -> None:
    # (not (Blocked ?d)): every obstacle clear of ?d (a test per obstacle), and ?d not broken
    # (a plain axiom: its negation is checked on the state); d1's test fails, d2 is broken
    axioms = """(:derived (Blocked ?d) (exists (?o) (and (Door ?d) (Obstacle ?o) (not (Clear ?d ?o)))))
  (:derived (Blocked ?d) (and (Door ?d) (Broken ?d)))"""
    truth = {"test-clear": {("d2", "o1"), ("d3", "o1")}}
    broken = [Atom("broken", ("d2",))]
    problem, calls = doors(axioms, "(and (Door ?d) (not (Blocked ?d)))", truth, broken)
    space = SkeletonSpace(problem)
    kids = space.children(space.root())
    assert [(k.action.args, k.stream_keys) for k in kids] == [
        (("d1",), ("test-clear(d1,o1)",)),
        (("d3",), ("test-clear(d3,o1)",)),
    ]
    res, phi = _solve(problem)
    assert res.solved, res.message
    assert [(a.name, a.args) for a in res.plan] == [("pass", ("d3",))]
    assert phi.attempts("test-clear(d1,o1)") >= 1 and phi.successes("test-clear(d1,o1)") == 0
    assert ("test-clear", "d2", "o1") not in calls  # d2 never planned: it is broken


UNSAFE = """(:derived (Unsafe ?d)
    (exists (?o ?w) (and (Door ?d) (Pair ?o ?w) (not (Clear ?d ?o)) (not (Wide ?d ?w)))))"""


def test_two_negated_atoms_in_one_unsafe_body_plan_a_disjunction_of_tests() -> None:
    # (not (Unsafe ?d)): for every pair (o, w), (Clear ?d o) or (Wide ?d w)
    pairs = [Atom("pair", ("o1", "w1")), Atom("pair", ("o2", "w2")), Atom("obstacle", ("o2",))]
    truth = {
        "test-clear": {("d2", "o2"), ("d3", "o1")},  # d1: neither test holds on (o1, w1)
        "test-wide": {("d1", "w2"), ("d2", "w1"), ("d3", "w2")},
    }
    problem, calls = doors(UNSAFE, "(and (Door ?d) (not (Unsafe ?d)))", truth, pairs)
    space = SkeletonSpace(problem)
    kids = space.children(space.root())
    assert sorted(kids[0].stream_keys) == [
        "test-clear|test-wide(d1,o1,d1,w1)",
        "test-clear|test-wide(d1,o2,d1,w2)",
    ]
    assert len(kids) == 3
    res, phi = _solve(problem)
    assert res.solved, res.message
    assert [(a.name, a.args) for a in res.plan] == [("pass", ("d2",))]

    def safe(d: str) -> bool:
        return all(
            (d, o) in truth["test-clear"] or (d, w) in truth["test-wide"]
            for o, w in (("o1", "w1"), ("o2", "w2"))
        )

    assert not safe("d1") and safe("d2")
    # the disjunction has its own key: d1's failed (both tests evaluated), d2's held
    assert phi.attempts("test-clear|test-wide(d1,o1,d1,w1)") >= 1
    assert phi.successes("test-clear|test-wide(d1,o1,d1,w1)") == 0
    assert phi.successes("test-clear|test-wide(d2,o1,d2,w1)") == 1
    assert phi.successes("test-clear|test-wide(d2,o2,d2,w2)") == 1
    assert ("test-clear", "d1", "o1") in calls and ("test-wide", "d1", "w1") in calls
    # the second test is evaluated only where the first fails
    assert ("test-wide", "d2", "w2") not in calls


def test_a_disjunction_with_a_fluent_test_reads_the_state_of_its_action() -> None:
    # test-wide reads (Through): d3 is wide on w1 only while no door has been passed; d2 is
    # clear of o1.  Passing d2 first (the join's order) leaves d3 unsafe: the plan must pass
    # d3 first.
    pairs = [Atom("pair", ("o1", "w1"))]
    problem, _ = doors(UNSAFE, "(and (Door ?d) (not (Unsafe ?d)))", {}, pairs)
    problem.goal = And((Atom("through", ("d2",)), Atom("through", ("d3",))))
    fluent = DOOR_STREAMS.replace(
        ":certified (Wide ?d ?w)", ":fluents (Through) :certified (Wide ?d ?w)"
    )
    problem.streams = parse_streams(fluent, "stream.pddl", problem.domain)
    seen: list[tuple[str, tuple[tuple[str, ...], ...]]] = []

    def wide(d: str, w: str, fluents: list[tuple[str, ...]]) -> bool:
        seen.append((d, tuple(sorted(fluents))))
        return (d, w) == ("d3", "w1") and not fluents

    problem.stream_map["test-wide"] = from_test(wide)
    problem.stream_map["test-clear"] = from_test(lambda d, o: d == "d2")
    res, phi = _solve(problem)
    assert res.solved, res.message
    assert [a.args for a in res.plan] == [("d3",), ("d2",)]
    # test-wide got each action's state; d3's disjunction after d2 failed under the key with
    # that state's fact, and held in the initial state
    assert ("d3", (("through", "d2"),)) in seen and ("d3", ()) in seen
    after = "test-clear|test-wide(d3,o1,d3,w1,through(d2))"
    assert phi.attempts(after) >= 1 and phi.successes(after) == 0
    assert phi.successes("test-clear|test-wide(d3,o1,d3,w1)") == 1


EXPOSED = """(:derived (Exposed) (exists (?d) (and (Through ?d) (not (Locked ?d)))))"""


def test_a_goal_over_a_negating_derived_predicate_is_planned_and_refined() -> None:
    # goal: Done, and every door passed is locked behind (not Exposed); d1 is first in every
    # join but is not locked: the goal's test on it fails, and the plan passes d2
    truth = {"test-locked": {("d2",), ("d3",)}}
    goal = And((Atom("done", ()), Not(Atom("exposed", ()))))
    problem, calls = doors(EXPOSED, "(Door ?d)", truth, [], goal)
    res, phi = _solve(problem)
    assert res.solved, res.message
    plan = [(a.name, a.args) for a in res.plan]
    assert plan == [("pass", ("d2",))]  # the goal action is the search's, not the plan's
    assert all(("test-locked", *args) in calls and args in truth["test-locked"] for _, args in plan)
    assert phi.attempts("test-locked(d1)") >= 1 and phi.successes("test-locked(d1)") == 0
    assert phi.successes("test-locked(d2)") == 1


def test_a_negated_certified_atom_in_the_goal_is_a_negated_test() -> None:
    # before: the goal read (not (Locked d1)) as "not known", and returned pass(d1) unrefined
    truth = {"test-locked": {("d1",)}}
    goal = And((Atom("done", ()), Not(Atom("locked", ("d1",)))))
    problem, _ = doors("", "(Door ?d)", truth, [], goal)
    res, phi = _solve(problem, max_skeletons=3)
    assert not res.solved
    assert phi.attempts("~test-locked(d1)") >= 1 and phi.successes("~test-locked(d1)") == 0
    # a positive use in the goal: (Open d2) holds by its second axiom only
    truth = {"test-locked": {("d1",), ("d2",)}}
    goal = And((Atom("done", ()), Atom("open", ("d2",))))
    problem, _ = doors(OPEN, "(Door ?d)", truth, [], goal)
    res, phi = _solve(problem)
    assert res.solved, res.message
    assert phi.successes("~test-jammed(d2)") == 1 and phi.successes("~test-locked(d2)") == 0


LID = """(define (domain lid)
  (:requirements :strips :negative-preconditions)
  (:predicates (Block ?b) (Lid ?l ?p) (AtPose ?b ?p) (Holding ?l) (Covered ?b) (Touched ?b)
               (Sealed ?b))
  (:action touch
    :parameters (?b ?l ?p)
    :precondition (and (Block ?b) (Lid ?l ?p) (Holding ?l) (not (Covered ?b)))
    :effect (and (Touched ?b) (AtPose ?l ?p) (not (Holding ?l))))
  (:action lift
    :parameters (?l ?p)
    :precondition (and (Lid ?l ?p) (AtPose ?l ?p))
    :effect (and (Holding ?l) (not (AtPose ?l ?p))))
  (:action seal
    :parameters (?b)
    :precondition (and (Touched ?b) (not (Covered ?b)))
    :effect (Sealed ?b)))
"""

LID_STREAMS = """(define (stream lid)
  (:stream test-covered
    :inputs (?b) :domain (Block ?b) :fluents (AtPose) :certified (Covered ?b)))
"""


class Height:
    def __init__(self, z: float) -> None:
        self.z = z

    def __repr__(self) -> str:
        return f"Height({self.z})"


def test_a_negated_fluent_test_is_evaluated_in_each_state_it_is_planned_in() -> None:
    # touching x drops the lid y onto it; sealing x needs it uncovered again, in that later
    # state: (touch, seal) would be a valid skeleton if the first negation were reused
    low, high = Height(0.0), Height(1.0)
    seen: list[frozenset[tuple[Any, ...]]] = []

    def covered(block: str, fluents: list[tuple[Any, ...]]) -> bool:
        seen.append(frozenset(fluents))
        mine = [p.z for _, b, p in fluents if b == block]
        return any(p.z > mine[0] for _, b, p in fluents if b != block)

    init = [("Block", "x"), ("AtPose", "x", low), ("Lid", "y", high), ("Holding", "y")]
    problem = to_problem(
        PDDLProblem(
            LID, {}, LID_STREAMS, {"test-covered": from_test(covered)}, init, ("Sealed", "x")
        )
    )
    phi = InMemoryFeasibility()
    res = lazy(problem, LazyConfig(), time_limit=20.0, feasibility=phi)
    plan, _, _ = solution_of(problem, res)
    assert plan is not None, res.message
    assert [a.name for a in plan] == ["touch", "lift", "seal"]
    # the plan's semantics, on the samplers: no action that needs (not (Covered x)) is applied
    # in a state where x is covered
    at = {"x": low}
    for a in plan:
        if a.name in ("touch", "seal"):
            assert not covered("x", [("atpose", b, p) for b, p in at.items()]), a
        if a.name == "touch":
            at["y"] = high
        if a.name == "lift":
            del at["y"]
    # Φ: the negated fluent test under its own key per state: it failed with the lid down
    keys = {key: (tries, wins) for key, tries, wins in phi.items()}
    alone, under = sorted((k for k in keys if k.startswith("~test-covered(x,")), key=len)
    assert alone == "~test-covered(x,atpose(x,@v0))"
    assert under.startswith("~test-covered(x,atpose(x,@v0),atpose(y,")
    assert keys[under][0] >= 1 and keys[under][1] == 0
    assert keys[alone][1] >= 2  # touch and seal, each evaluated in its own state
    assert not any(k.startswith("test-covered(") for k in keys)  # the positive key is another


def test_a_positive_fluent_test_is_also_evaluated_in_each_state() -> None:
    # the same domain with the positive form, (Bare ?b) certified by a fluent test: its fact
    # from touch's state must not stand for seal's (the lid is down by then)
    low, high = Height(0.0), Height(1.0)
    domain = LID.replace("(not (Covered ?b))", "(Bare ?b)").replace("(Covered ?b)", "(Bare ?b)")
    streams = LID_STREAMS.replace("test-covered", "test-bare").replace("Covered", "Bare")

    def bare(block: str, fluents: list[tuple[Any, ...]]) -> bool:
        mine = [p.z for _, b, p in fluents if b == block]
        return not any(p.z > mine[0] for _, b, p in fluents if b != block)

    init = [("Block", "x"), ("AtPose", "x", low), ("Lid", "y", high), ("Holding", "y")]
    stream_map = {"test-bare": from_test(bare)}
    problem = to_problem(PDDLProblem(domain, {}, streams, stream_map, init, ("Sealed", "x")))
    phi = InMemoryFeasibility()
    res = lazy(problem, LazyConfig(), time_limit=20.0, feasibility=phi)
    plan, _, _ = solution_of(problem, res)
    assert plan is not None, res.message
    assert [a.name for a in plan] == ["touch", "lift", "seal"]
    under = [k for k, _, _ in phi.items() if k.startswith("test-bare(x,atpose(x,@v0),atpose")]
    assert under and all(phi.successes(k) == 0 for k in under)


def test_an_existential_goal_over_a_negated_test() -> None:
    # some door passed is not locked: d1 is locked, so the goal's binding ?d = d1 fails at
    # refinement and the plan passes d2
    truth = {"test-locked": {("d1",)}}
    d = Parameter("?d")
    goal = Exists((d,), And((Atom("through", ("?d",)), Not(Atom("locked", ("?d",))))))
    problem, _ = doors("", "(Door ?d)", truth, [], goal)
    res, phi = _solve(problem)
    assert res.solved, res.message
    assert [(a.name, a.args) for a in res.plan] == [("pass", ("d2",))]
    assert phi.attempts("~test-locked(d1)") >= 1 and phi.successes("~test-locked(d1)") == 0
    assert phi.successes("~test-locked(d2)") == 1
