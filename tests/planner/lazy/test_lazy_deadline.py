"""LAZY honours its deadline and cancel flag within 0.5 s wherever the long work is: a node
expansion with a huge join, building the optimistic relaxed task, and a sampler that runs long
inside one evaluation (it polls ``lazytamp.planner.samplers.stop_requested``, as the rearrangement
domain's RRT does).  Each problem would take many seconds without the checks."""

from __future__ import annotations

import threading
import time

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.pddl.model import And, Atom
from lazytamp.planner.pddl.parser import parse_domain, parse_problem, parse_streams
from lazytamp.planner.samplers import from_gen_fn, stop_requested
from lazytamp.planner.structs import LazyConfig, PDDLStreamProblem

SLACK = 0.5  # the brief: a run ends within 0.5 s of its deadline

DOMAIN = """
(define (domain wide)
  (:requirements :strips :negative-preconditions)
  (:predicates (item ?x) (done ?a ?b ?c ?d) (ok ?x ?q) (reached))
  (:action quad
    :parameters (?a ?b ?c ?d)
    :precondition (and (item ?a) (item ?b) (item ?c) (item ?d) (not (item ?a)))
    :effect (done ?a ?b ?c ?d))
  (:action finish
    :parameters (?x ?q)
    :precondition (and (item ?x) (ok ?x ?q))
    :effect (reached)))
"""

STREAMS = """
(define (stream wide)
  (:stream sample-ok
    :inputs (?x)
    :domain (item ?x)
    :outputs (?q)
    :certified (ok ?x ?q)))
"""


def _problem(n: int, sampler) -> PDDLStreamProblem:  # noqa: ANN001
    domain = parse_domain(DOMAIN, "wide-domain.pddl")
    objs = " ".join(f"i{k}" for k in range(n))
    inits = " ".join(f"(item i{k})" for k in range(n))
    prob = parse_problem(
        f"(define (problem w) (:domain wide) (:objects {objs}) (:init {inits}) (:goal (reached)))",
        "wide-problem.pddl",
        domain,
    )
    streams = parse_streams(STREAMS, "wide-stream.pddl", domain)
    values = {f"i{k}": k for k in range(n)}
    return PDDLStreamProblem(
        domain, streams, {"sample-ok": from_gen_fn(sampler)}, prob.init, prob.goal, values, "w"
    )


def _quick(x):  # noqa: ANN001, ANN202
    while True:
        yield (x,)


def _timed(problem: PDDLStreamProblem, config: LazyConfig, limit: float, **kw):  # noqa: ANN003
    t0 = time.perf_counter()
    res = lazy(problem, config, time_limit=limit, **kw)
    return res, time.perf_counter() - t0


def test_a_huge_node_expansion_stops_at_the_deadline() -> None:
    # the root's join of quad has 56^4 = 9.8 M rows (every one fails a check): many seconds
    res, elapsed = _timed(_problem(56, _quick), LazyConfig(heuristic="zero"), 0.3)
    assert res.status == "deadline", res.message
    assert "search" in res.message
    assert elapsed <= 0.3 + SLACK, elapsed


def test_a_huge_expansion_stops_on_cancel() -> None:
    cancel = threading.Event()
    threading.Timer(0.3, cancel.set).start()
    res, elapsed = _timed(_problem(56, _quick), LazyConfig(heuristic="zero"), 60.0, cancel=cancel)
    assert res.status == "cancelled", res.message
    assert elapsed <= 0.3 + SLACK, elapsed


def test_building_the_relaxed_task_counts_and_stops_at_the_deadline() -> None:
    # h_add's relaxed grounding ignores the negative precondition: 40^4 relaxed operators
    res, elapsed = _timed(_problem(40, _quick), LazyConfig(heuristic="hadd"), 0.3)
    assert res.status == "deadline", res.message
    assert "building the search space" in res.message
    assert elapsed <= 0.3 + SLACK, elapsed


def test_time_spent_before_the_call_counts_when_started_is_given() -> None:
    problem = _problem(3, _quick)
    started = time.perf_counter() - 5.0  # as if building the problem had taken 5 s
    res = lazy(problem, LazyConfig(), time_limit=1.0, started=started)
    assert res.status == "deadline"
    assert res.stats.total_seconds >= 5.0


def test_a_long_sampler_that_polls_stop_requested_is_cut_short_and_not_recorded() -> None:
    polled = []

    def slow(x):  # noqa: ANN001, ANN202 - one evaluation "runs an RRT" for up to 20 s
        while True:
            t0 = time.perf_counter()
            while not stop_requested():
                assert time.perf_counter() - t0 < 20.0, "never told to stop"
                time.sleep(0.002)
            polled.append(x)
            yield None  # gave up: a failed attempt

    table = InMemoryFeasibility()
    assert not stop_requested()  # outside a run
    res, elapsed = _timed(_problem(2, slow), LazyConfig(), 0.4, feasibility=table)
    assert res.status == "deadline", res.message
    assert "refinement" in res.message
    assert polled, "the sampler ran"
    assert elapsed <= 0.4 + SLACK, elapsed
    # the evaluation cut short by the deadline is not a refutation: Φ is untouched
    assert table.attempts("sample-ok(i0)") == 0 and table.attempts("sample-ok(i1)") == 0
    assert not stop_requested()  # the scope ends with the evaluation


def test_quick_problem_still_solves() -> None:
    res, _ = _timed(_problem(3, _quick), LazyConfig(), 10.0)
    assert res.status == "solved", res.message
    assert [a.name for a in res.plan] == ["finish"]


GOAL_DOMAIN = """
(define (domain many)
  (:requirements :strips)
  (:predicates (item ?x) (ok ?x ?q) (reached))
  (:action finish
    :parameters (?x ?q)
    :precondition (and (item ?x) (ok ?x ?q))
    :effect (reached)))
"""


def _goal_problem(n: int) -> PDDLStreamProblem:
    """A goal of n + 1 facts: every (item i_k), which the initial state holds, and (reached)."""
    domain = parse_domain(GOAL_DOMAIN, "many-domain.pddl")
    streams = parse_streams(STREAMS.replace("wide", "many"), "many-stream.pddl", domain)
    init = frozenset(Atom("item", (f"i{k}",)) for k in range(n))
    goal = And((*(Atom("item", (f"i{k}",)) for k in range(n)), Atom("reached", ())))
    values = {f"i{k}": k for k in range(n)}
    samplers = {"sample-ok": from_gen_fn(_quick)}
    return PDDLStreamProblem(domain, streams, samplers, init, goal, values, "many")


def test_a_goal_of_5000_facts_is_solved_well_within_its_limit() -> None:
    for heuristic in ("hadd", "zero"):
        res, elapsed = _timed(_goal_problem(5000), LazyConfig(heuristic=heuristic), 3.0)
        assert res.status == "solved", res.message
        assert [a.name for a in res.plan] == ["finish"]
        assert elapsed <= 3.0, elapsed


def test_a_goal_of_50000_facts_stops_at_the_deadline() -> None:
    problem = _goal_problem(50_000)
    for heuristic in ("hadd", "zero"):
        res, elapsed = _timed(problem, LazyConfig(heuristic=heuristic), 0.3)
        assert res.status in ("deadline", "solved"), res.message
        assert elapsed <= 0.3 + SLACK, (heuristic, elapsed)
