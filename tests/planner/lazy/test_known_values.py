"""Known-value binding (``PDDLStreamProblem.known_values``): PDDLStream's semantics of the
stream-certified preconditions (paper, Section "Lazy Stream Instantiation in Skeleton Search").

With it on, an action parameter that only certified preconditions constrain may be an object
the skeleton already has (an initial conf, an earlier output), and a stream input the goal atom
leaves open may be an existing object of the instance's domain facts or another instance's
output: "move to the IK conf, then pick" and "return to the start conf" have stream plans.  An
existing object bound as a stream input keeps its own CG key (Section "Computation Graph
Keys"); two samples of one stream inside one skeleton stay two objects.  Off (the project's own
domains), the planner is unchanged.
"""

from __future__ import annotations

import dataclasses

import pytest

from lazytamp.planner import PDDLProblem, solve
from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.priority import feedback_cost
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.lazy.streams import StreamPlanner
from lazytamp.planner.pddl.parser import parse_domain, parse_streams
from lazytamp.planner.pddlstream import And, from_fn, to_problem
from lazytamp.planner.structs import LazyConfig
from tests.planner.lazy.test_duplicate_objects import roadmap_problem

DOMAIN = """(define (domain reach)
  (:requirements :strips)
  (:predicates (Conf ?q) (Pose ?p) (Kin ?p ?q) (Motion ?q1 ?t ?q2) (AtConf ?q) (AtPose ?p)
               (Holding ?p) (HandEmpty))
  (:action move
    :parameters (?q1 ?t ?q2)
    :precondition (and (AtConf ?q1) (Motion ?q1 ?t ?q2))
    :effect (and (AtConf ?q2) (not (AtConf ?q1))))
  (:action pick
    :parameters (?p ?q)
    :precondition (and (AtConf ?q) (Kin ?p ?q) (AtPose ?p) (HandEmpty))
    :effect (and (Holding ?p) (not (AtPose ?p)) (not (HandEmpty)))))
"""

STREAMS = """(define (stream reach)
  (:stream s-ik
    :inputs (?p) :domain (Pose ?p) :outputs (?q) :certified (and (Kin ?p ?q) (Conf ?q)))
  (:stream s-motion
    :inputs (?q1 ?q2) :domain (and (Conf ?q1) (Conf ?q2)) :outputs (?t)
    :certified (Motion ?q1 ?t ?q2)))
"""

Q0, P0 = (0.0, 5.0), (3.0, 0.0)


def reach_problem() -> PDDLProblem:
    """Pick the block at P0 from its IK conf, and be back at the start conf Q0."""
    stream_map = {
        "s-ik": from_fn(lambda p: ((p[0], 4.0),)),
        "s-motion": from_fn(lambda q1, q2: ((q1, q2),)),
    }
    init = [("Conf", Q0), ("AtConf", Q0), ("Pose", P0), ("AtPose", P0), ("HandEmpty",)]
    goal = And(("Holding", P0), ("AtConf", Q0))
    return PDDLProblem(DOMAIN, {}, STREAMS, stream_map, init, goal)


def test_the_pddlstream_entry_point_turns_known_values_on_and_the_model_defaults_off():
    problem = to_problem(reach_problem())
    assert problem.known_values
    off = dataclasses.replace(problem, known_values=False)
    assert not off.known_values
    assert not roadmap_problem().known_values  # the planner's own problem model: off


def test_known_conf_motion_moves_to_the_ik_conf_picks_and_returns_to_the_start():
    solution = solve(reach_problem(), max_time=10.0)
    assert solution.plan is not None, solution.result and solution.result.message
    steps = [(a.name, a.args) for a in solution.plan]
    assert [name for name, _ in steps] == ["move", "pick", "move"]
    # replay: each move starts where the robot is, along its trajectory, to the IK conf and back
    (q1, t1, q2), (p, q), (q3, t2, q4) = (args for _, args in steps)
    assert q1 == Q0 and t1 == (Q0, q2) and q2 == (P0[0], 4.0)
    assert (p, q) == (P0, q2)
    assert q3 == q2 and t2 == (q2, Q0) and q4 == Q0  # the start conf: a known value


def test_without_known_values_the_start_conf_is_never_a_motion_target():
    problem = dataclasses.replace(to_problem(reach_problem()), known_values=False)
    assert lazy(problem, LazyConfig(), time_limit=10.0).status == "no_skeleton"


def test_an_existing_object_bound_as_a_stream_input_keeps_its_own_cg_key():
    space = SkeletonSpace(to_problem(reach_problem()))
    root = space.root()
    # the root's moves: to the start conf itself (a known value) and to a fresh IK conf
    targets = {c.action.args[2]: c for c in space.children(root)}
    q0 = next(a for a in targets if not a.startswith("#"))
    assert space.key_of(q0) == q0  # an initial object is its own CG key
    (to_ik,) = (c for a, c in targets.items() if a.startswith("#"))
    pick = next(c for c in space.children(to_ik) if c.action.name == "pick")
    assert pick.action.streams == ()  # Kin(p0, q) is certified in the CG already: no new instance
    (back,) = (c for c in space.children(pick) if c.action.args[2] == q0)
    (motion,) = back.action.streams
    ik_conf = to_ik.action.args[2]
    # the earlier output keeps its key, the initial conf its name
    assert motion.inputs == (ik_conf, q0)
    assert motion.key == f"s-motion({space.key_of(ik_conf)},{q0})"


def test_known_values_keep_two_samples_of_one_stream_apart():
    """The roadmap plan needs two samples of ``sample-conf(env)``: still found with known-value
    binding on (an existing conf is also a candidate, never merged with a new sample)."""
    problem = dataclasses.replace(roadmap_problem(), known_values=True)
    res = lazy(problem, LazyConfig(), time_limit=10.0, seed=0)
    assert res.status == "solved", res.message
    inspected = [a.values["?q"] for a in res.plan if a.name.startswith("inspect")]
    assert len(inspected) == 2 and inspected[0] != inspected[1]


def test_stream_inputs_bind_to_existing_objects_or_to_another_instances_output():
    domain = parse_domain(DOMAIN)
    streams = parse_streams(STREAMS, "s.pddl", domain).streams
    facts = {"conf": {("q0",): None}, "pose": {("p0",): None}}
    goal = [("motion", ("q0", "?t", "?q2"))]
    plans = StreamPlanner(streams, known=True).plan(goal, ("?t", "?q2"), facts)
    shapes = {
        (tuple((i.stream.name, i.inputs) for i in plan.instances), plan.bound) for plan in plans
    }
    assert shapes == {
        ((("s-motion", ("q0", "q0")),), (("?q2", "q0"),)),  # ?q2 := q0, a known value
        ((("s-ik", ("p0",)), ("s-motion", ("q0", "?q2"))), ()),  # ?q2 := ik(p0), chained
    }
    # without known values ?q2 is always a fresh output: the start conf is no target
    (plan,) = StreamPlanner(streams).plan(goal, ("?t", "?q2"), facts)
    assert [i.stream.name for i in plan.instances] == ["s-ik", "s-motion"]
    # an action parameter bound by a fact at hand comes back in ``bound``
    facts["kin"] = {("p0", "q7"): None}
    plans = StreamPlanner(streams, known=True).plan([("kin", ("p0", "?q"))], ("?q",), facts)
    assert [(len(p.instances), p.bound) for p in plans] == [(0, (("?q", "q7"),)), (1, ())]


@pytest.mark.parametrize(
    ("cost", "phi", "expected"),
    [(1.0, 1.0, 1.0), (10.0, 0.5, 20.0), (0.0, 1.0, 0.0), (0.0, 0.25, 3.0), (0.5, 0.5, 1.5)],
)
def test_feedback_still_penalises_an_action_whose_cost_is_zero_in_search(cost, phi, expected):
    assert feedback_cost(cost, phi) == pytest.approx(expected)
