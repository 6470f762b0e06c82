"""PDDLStream stream declarations (Paper, Background: streams Psi), parsed as PDDLStream writes them."""

from __future__ import annotations

import pytest

from lazytamp.planner.pddl import PDDLError, parse_domain, parse_streams
from lazytamp.planner.pddl.model import Atom

# A pick-and-place domain in the style of PDDLStream's examples (mixed case on purpose).
DOMAIN = """
(define (domain pick-and-place)
  (:requirements :strips :equality :derived-predicates :action-costs)
  (:predicates
    (Conf ?q) (Pose ?b ?p) (Grasp ?b ?g) (Kin ?b ?p ?g ?q) (Motion ?q1 ?t ?q2) (Traj ?t)
    (CFree ?b1 ?p1 ?b2 ?p2) (TrajCollision ?t ?b ?p)
    (AtPose ?b ?p) (AtGrasp ?b ?g) (HandEmpty) (AtConf ?q) (CanMove)
    (Unsafe ?t))
  (:functions (total-cost) (Dist ?q1 ?q2))
  (:derived (Unsafe ?t) (exists (?b ?p) (and (Traj ?t) (Pose ?b ?p) (AtPose ?b ?p)
                                             (TrajCollision ?t ?b ?p))))
  (:action move
    :parameters (?q1 ?t ?q2)
    :precondition (and (Motion ?q1 ?t ?q2) (AtConf ?q1) (CanMove) (not (Unsafe ?t)))
    :effect (and (AtConf ?q2) (not (AtConf ?q1)) (not (CanMove))
                 (increase (total-cost) (Dist ?q1 ?q2))))
  (:action pick
    :parameters (?b ?p ?g ?q)
    :precondition (and (Kin ?b ?p ?g ?q) (AtPose ?b ?p) (HandEmpty) (AtConf ?q))
    :effect (and (AtGrasp ?b ?g) (CanMove) (not (AtPose ?b ?p)) (not (HandEmpty))
                 (increase (total-cost) 1))))
"""

STREAMS = """
(define (stream pick-and-place)
  ; a generator stream
  (:stream sample-grasp
    :inputs (?b ?p)
    :domain (Pose ?b ?p)
    :outputs (?g ?q)
    :certified (and (Grasp ?b ?g) (Conf ?q) (Kin ?b ?p ?g ?q)))
  (:stream plan-motion
    :inputs (?q1 ?q2)
    :domain (and (Conf ?q1) (Conf ?q2))
    :outputs (?t)
    :certified (and (Traj ?t) (Motion ?q1 ?t ?q2)))
  ; a test: no outputs
  (:stream test-cfree
    :inputs (?b1 ?p1 ?b2 ?p2)
    :domain (and (Pose ?b1 ?p1) (Pose ?b2 ?p2))
    :certified (CFree ?b1 ?p1 ?b2 ?p2))
  ; a stream without :domain
  (:stream sample-conf
    :outputs (?q)
    :certified (Conf ?q))
  (:function (Dist ?q1 ?q2) (and (Conf ?q1) (Conf ?q2)))
  (:predicate (TrajCollision ?t ?b ?p) (and (Traj ?t) (Pose ?b ?p))))
"""


@pytest.fixture(scope="module")
def domain():
    return parse_domain(DOMAIN, "domain.pddl")


def test_stream_file_model(domain) -> None:
    sf = parse_streams(STREAMS, "stream.pddl", domain)
    assert sf.name == "pick-and-place" and sf.source == "stream.pddl"
    assert [s.name for s in sf.streams] == [
        "sample-grasp",
        "plan-motion",
        "test-cfree",
        "sample-conf",
    ]
    grasp = sf.stream("sample-grasp")
    assert grasp.inputs == ("?b", "?p") and grasp.outputs == ("?g", "?q")
    assert grasp.domain == (Atom("pose", ("?b", "?p")),)
    assert grasp.certified == (
        Atom("grasp", ("?b", "?g")),
        Atom("conf", ("?q",)),
        Atom("kin", ("?b", "?p", "?g", "?q")),
    )
    assert not grasp.is_test
    assert (grasp.loc.line, grasp.loc.col) == (4, 12)
    test = sf.stream("test-cfree")
    assert test.is_test and test.outputs == ()
    assert test.certified == (Atom("cfree", ("?b1", "?p1", "?b2", "?p2")),)
    conf = sf.stream("sample-conf")
    assert conf.inputs == () and conf.domain == () and conf.certified == (Atom("conf", ("?q",)),)
    (fn,) = sf.functions
    assert fn.head == Atom("dist", ("?q1", "?q2"))
    assert fn.domain == (Atom("conf", ("?q1",)), Atom("conf", ("?q2",)))
    (pred,) = sf.predicates
    assert pred.head == Atom("trajcollision", ("?t", "?b", "?p"))
    assert pred.domain == (Atom("traj", ("?t",)), Atom("pose", ("?b", "?p")))
    assert sf.certified_predicates == {"grasp", "conf", "kin", "traj", "motion", "cfree"}
    assert not (sf.certified_predicates & domain.fluent_predicates)


def test_streams_without_domain_check_structure_only() -> None:
    sf = parse_streams(STREAMS.replace("(Conf ?q))", "(Anything ?q))"))
    assert sf.stream("sample-conf").certified == (Atom("anything", ("?q",)),)
    with pytest.raises(PDDLError, match=r"output \?q of stream 'sample-conf' is also an input"):
        parse_streams(STREAMS.replace(":outputs (?q)\n", ":inputs (?q) :outputs (?q)\n"))


def test_external_predicate_must_not_be_fluent(domain) -> None:
    text = STREAMS.replace("(:predicate (TrajCollision ?t ?b ?p)", "(:predicate (AtConf ?t)")
    with pytest.raises(PDDLError) as info:
        parse_streams(text, "s.pddl", domain)
    assert "external predicate 'atconf' is fluent" in info.value.message
    assert (info.value.location.line, info.value.location.col) == (24, 16)


def test_function_arity_checked(domain) -> None:
    with pytest.raises(PDDLError, match="function 'dist' has arity 2 in the domain but 1 here"):
        parse_streams(STREAMS.replace("(Dist ?q1 ?q2) (and", "(Dist ?q1) (and"), domain=domain)


def test_typed_stream_inputs_rejected() -> None:
    with pytest.raises(PDDLError) as info:
        parse_streams("(define (stream s) (:stream a :inputs (?x - conf)))")
    assert "stream variables are untyped" in info.value.message
    assert info.value.location.col == 43
