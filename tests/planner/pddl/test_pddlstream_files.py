"""PDDLStream's own domain and stream files parse unchanged: predicates only the streams use,
stream ``:function`` heads and cost functions need no declaration in the domain, ``:rule`` and
``:fluents`` are read; the real errors (one arity per name) keep their file:line:col.  The
example pairs kept beside the repository are parsed when present (skipped otherwise)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lazytamp.planner.lazy.algorithm import check_stream_map
from lazytamp.planner.pddl import load_domain, load_streams
from lazytamp.planner.pddl.model import TRUE, Location, PDDLError
from lazytamp.planner.pddl.parser import merge_streams, parse_domain, parse_streams
from lazytamp.planner.structs import PDDLStreamProblem

SHARED = Path(__file__).resolve().parents[3] / ".." / "shared"
EXAMPLES = SHARED / "benchmarks" / "pddlstream"
PAIRS = ("continuous_tamp", "discrete_tamp", "kuka")

DOMAIN = """(define (domain carry)
  (:requirements :strips :action-costs)
  (:predicates (conf ?q) (kin ?q ?p) (pose ?p) (atconf ?q) (at ?p) (holding))
  (:action move :parameters (?q1 ?q2) :precondition (and (atconf ?q1) (conf ?q2))
    :effect (and (atconf ?q2) (not (atconf ?q1)) (increase (total-cost) (dist ?q1 ?q2))))
  (:action pick :parameters (?q ?p) :precondition (and (atconf ?q) (kin ?q ?p) (at ?p))
    :effect (and (holding) (increase (total-cost) (dist ?q ?q)))))
"""

STREAMS = """(define (stream carry)
  (:rule :inputs (?q ?p) :domain (kin ?q ?p) :certified (conf ?q))
  (:stream ik :inputs (?p) :domain (and (pose ?p) (reachable ?p)) :outputs (?q)
    :certified (kin ?q ?p))
  (:stream motion :inputs (?q1 ?q2) :domain (and (conf ?q1) (conf ?q2)) :fluents (at)
    :certified (reachable ?q2))
  (:function (dist ?q1 ?q2) (and (conf ?q1) (conf ?q2)))
  (:function (duration ?t) (traj ?t)))
"""


def test_undeclared_cost_functions_are_declared_by_their_first_use():
    domain = parse_domain(DOMAIN)
    assert [len(domain.functions[f].parameters) for f in ("total-cost", "dist")] == [0, 2]
    bad = DOMAIN.replace("(dist ?q ?q)", "(dist ?q)")
    with pytest.raises(PDDLError, match="function 'dist' has arity 2 but is used with 1") as e:
        parse_domain(bad, "d.pddl")
    assert (e.value.location.line, e.value.location.col) == (7, 52)


def test_stream_only_predicates_functions_rules_and_fluents_are_read():
    streams = parse_streams(STREAMS, "s.pddl", parse_domain(DOMAIN))
    rule = streams.streams[0]
    assert rule.name == "rule-1" and rule.rule and rule.outputs == ()
    assert [a.predicate for a in rule.certified] == ["conf"]
    assert streams.stream("ik").domain[1].predicate == "reachable"  # in no :predicates
    assert streams.stream("motion").fluents == ("at",)
    assert [f.head.predicate for f in streams.functions] == ["dist", "duration"]


@pytest.mark.parametrize(
    ("text", "message", "line", "col"),
    [
        (
            STREAMS.replace("(reachable ?q2)", "(reachable ?q1 ?q2)"),
            "predicate 'reachable' is used with 2 arguments in :certified of stream 'motion'"
            " but with 1 at s.pddl:3:52",
            6,
            17,
        ),
        (STREAMS.replace(":fluents (at)", ":fluents (at2)"), "unknown predicate 'at2'", 5, 83),
        (STREAMS.replace("(:rule :inputs", "(:rule :outputs (?z) :inputs"), "':outputs'", 2, 10),
        (
            STREAMS.replace("(duration ?t) (traj ?t)", "(duration ?t) (conf ?t ?t)"),
            "predicate 'conf' has arity 1 but is used with 2 arguments",
            8,
            29,
        ),
    ],
)
def test_real_errors_keep_their_location(text, message, line, col):
    with pytest.raises(PDDLError) as e:
        parse_streams(text, "s.pddl", parse_domain(DOMAIN))
    assert message in e.value.message
    assert (e.value.location.line, e.value.location.col) == (line, col), str(e.value)


@pytest.mark.shared
@pytest.mark.skipif(not EXAMPLES.is_dir(), reason=f"PDDLStream examples absent: {EXAMPLES}")
@pytest.mark.parametrize("name", PAIRS)
def test_pddlstream_example_pairs_parse(name):
    domain = load_domain(EXAMPLES / name / "domain.pddl")
    streams = load_streams(EXAMPLES / name / "stream.pddl", domain)
    assert streams.streams and all(s.loc is not None for s in streams.streams)


OPTIMIZER = """(define (stream opt)
  (:optimizer gurobi
    (:variable ?p :inputs (?b ?r) :domain (Placeable ?b ?r) :graph (Pose ?b ?p))
    (:constraint (CFree ?b1 ?p1 ?b2 ?p2) :necessary (and (Pose ?b1 ?p1) (Pose ?b2 ?p2)))
    (:objective Distance)))
"""


def test_an_optimizer_is_read_with_its_parts_and_refused_when_planning():
    streams = parse_streams(OPTIMIZER, "o.pddl")
    (opt,) = streams.optimizers
    assert opt.name == "gurobi"
    assert [(kind, loc.line) for kind, loc in opt.parts] == [
        (":variable", 3),
        (":constraint", 4),
        (":objective", 5),
    ]
    problem = PDDLStreamProblem(parse_domain(DOMAIN), streams, {}, frozenset(), TRUE)
    with pytest.raises(
        ValueError, match=r"not supported yet by LAZY: optimizer\(s\) 'gurobi' at o.pddl:2:3"
    ):
        check_stream_map(problem)
    bad = OPTIMIZER.replace("(:objective Distance)", "(:cost Distance)")
    with pytest.raises(PDDLError, match="expected one of") as e:
        parse_streams(bad, "o.pddl")
    assert (e.value.location.line, e.value.location.col) == (5, 5)


def test_several_stream_files_merge_and_their_clashes_are_located():
    domain = parse_domain(DOMAIN)
    first = parse_streams(STREAMS, "a.pddl", domain)
    second = parse_streams(
        """(define (stream more)
  (:rule :inputs (?p) :domain (pose ?p) :certified (placed ?p))
  (:stream lift :inputs (?q) :domain (conf ?q) :outputs (?p) :certified (pose ?p)))
""",
        "b.pddl",
        domain,
    )
    merged = merge_streams([first, second])
    assert [s.name for s in merged.streams] == ["rule-1", "ik", "motion", "rule-2", "lift"]
    assert merged.stream("rule-2").loc == Location("b.pddl", 2, 4)
    assert len(merged.functions) == 2
    again = parse_streams(
        STREAMS.replace("(define (stream carry)", "(define (stream c2)"), "c.pddl", domain
    )
    with pytest.raises(
        PDDLError, match=r"stream 'ik' is declared again \(first at a.pddl:3:12\)"
    ) as e:
        merge_streams([first, again])
    assert str(e.value.location) == "c.pddl:3:12"
    clash = parse_streams(
        "(define (stream x) (:stream s :inputs (?q) :domain (reachable ?q ?q) :outputs (?z)"
        " :certified (pose ?z)))",
        "d.pddl",
    )
    with pytest.raises(PDDLError, match="'reachable' is used with 2 arguments here but with 1"):
        merge_streams([first, clash])
