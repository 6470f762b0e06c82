"""A stream-certified atom in the antecedent of a universal precondition, as PDDLStream's
continuous_tamp writes ``(forall (?b2 ?p2) (imply (and (Pose ?b2 ?p2) (AtPose ?b2 ?p2))
(CFree ...)))``: matched against the node's facts (initial and certified in its CG), it plans as
the form without it; inside a negation it stays a located error."""

from __future__ import annotations

import pytest

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.pddl.model import PDDLError
from lazytamp.planner.pddl.parser import parse_domain, parse_streams
from lazytamp.planner.samplers import from_test
from tests.planner.pickplace_problem import DATA, make_problem

PLAIN = "(imply (and (AtPose ?b2 ?p2) (not (= ?b2 ?b)))"


def _problem(antecedent: str, tested: list):
    text = (DATA / "domain.pddl").read_text()
    assert PLAIN in text
    domain = parse_domain(text.replace(PLAIN, antecedent), "domain.pddl")
    streams = parse_streams((DATA / "stream.pddl").read_text(), "stream.pddl", domain)
    problem = make_problem(2, locked=())
    problem.domain, problem.streams = domain, streams

    def cfree(q, b, p):
        tested.append((b, p))
        return True

    problem.stream_map["test-cfree"] = from_test(cfree)
    return problem


def test_a_certified_atom_in_the_antecedent_plans_like_the_form_without_it():
    plain: list = []
    with_pose: list = []
    base = lazy(_problem(PLAIN, plain), time_limit=20.0)
    res = lazy(
        _problem("(imply (and (Pose ?b2 ?p2) (AtPose ?b2 ?p2) (not (= ?b2 ?b)))", with_pose),
        time_limit=20.0,
    )
    assert base.solved and res.solved, res.message
    assert [(a.name, a.args) for a in res.plan] == [(a.name, a.args) for a in base.plan]
    assert ("b2", "p2") in with_pose and sorted(with_pose) == sorted(plain)


def test_a_certified_atom_under_a_negation_in_the_antecedent_is_refused():
    bad = "(imply (and (AtPose ?b2 ?p2) (not (Pose ?b2 ?p2)))"
    with pytest.raises(PDDLError, match=r"stream-certified predicate\(s\) cfree, pose"):
        SkeletonSpace(_problem(bad, []))
