"""A PDDLStream ``:rule`` needs no sampler (its certified facts hold wherever its domain does) and
plans like an always-true test; a fluent stream (``:fluents``) plans like a stream whose sampler
also receives the state's facts (``fluents=``)."""

from __future__ import annotations

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.pddl.model import Atom
from lazytamp.planner.pddl.parser import parse_domain, parse_streams
from lazytamp.planner.samplers import from_fn
from lazytamp.planner.structs import PDDLStreamProblem

DOMAIN = """(define (domain carry)
  (:predicates (conf ?q) (kin ?q ?p) (pose ?p) (atconf ?q) (at ?p) (holding))
  (:action move :parameters (?q1 ?q2) :precondition (and (atconf ?q1) (conf ?q2))
    :effect (and (atconf ?q2) (not (atconf ?q1))))
  (:action pick :parameters (?q ?p) :precondition (and (atconf ?q) (kin ?q ?p) (at ?p))
    :effect (holding)))
"""

STREAMS = """(define (stream carry)
  (:rule :inputs (?q ?p) :domain (kin ?q ?p) :certified (conf ?q))
  (:stream ik :inputs (?p) :domain (pose ?p) :outputs (?q) :certified (kin ?q ?p)))
"""


def _problem(streams: str = STREAMS) -> PDDLStreamProblem:
    domain = parse_domain(DOMAIN)
    init = {Atom("atconf", ("q0",)), Atom("conf", ("q0",)), Atom("pose", ("p1",))}
    init.add(Atom("at", ("p1",)))
    return PDDLStreamProblem(
        domain,
        parse_streams(streams, "s.pddl", domain),
        {"ik": from_fn(lambda p: (f"above-{p}",))},
        frozenset(init),
        Atom("holding", ()),
        values={"p1": 1.5},
    )


def test_a_rule_certifies_its_facts_without_a_sampler():
    res = lazy(_problem(), time_limit=10.0)
    assert res.solved, res.message
    assert [a.name for a in res.plan] == ["move", "pick"]
    assert res.plan[0].values["?q2"] == "above-1.5"


def test_a_fluent_stream_plans_and_its_sampler_receives_the_states_facts():
    text = STREAMS.replace(":outputs (?q)", ":fluents (at) :outputs (?q)")
    problem = _problem(text)
    seen = []

    def ik(p, fluents):
        seen.append(fluents)
        return (f"above-{p}",)

    problem.stream_map = {"ik": from_fn(ik)}
    res = lazy(problem, time_limit=10.0)
    assert res.solved, res.message
    assert seen == [[("at", 1.5)]]  # the fact (at p1) on p1's value, as PDDLStream passes it
