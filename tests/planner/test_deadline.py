"""The time limit in every phase of a classical run (``lazytamp.planner.deadline``): parsing a
text of megabytes, grounding a domain that explodes, building the relaxed task of a heuristic
over a million operators and an expansion with thousands of children each stop within 0.5 s
of the limit; without the checks each takes many seconds.  (LAZY's phases:
tests/planner/lazy/test_lazy_deadline.py.)"""

from __future__ import annotations

import dataclasses
import gc
import time

import pytest

from lazytamp.planner.classical.grounding import ground
from lazytamp.planner.classical.planning import plan, search_task
from lazytamp.planner.deadline import Interrupted, Poll, time_limit_check
from lazytamp.planner.heuristics.relaxed import make_state_heuristic
from lazytamp.planner.pddl import parse_domain, parse_problem
from tests.planner.deadline_inputs import TRI_DOMAIN, tri_problem

SLACK = 0.5  # a run ends within 0.5 s of its limit
LIMIT = 0.3


@pytest.fixture(autouse=True)
def _quiet_collector():  # noqa: ANN202
    """The objects earlier tests left (a whole suite's) out of the cyclic collector's full
    passes while these are timed: a run in its own process does not carry them."""
    gc.collect()
    gc.freeze()
    yield
    gc.unfreeze()


def test_poll_asks_every_kth_call_and_raises_once_time_is_up() -> None:
    asked = []

    def stop() -> bool:
        asked.append(1)
        return len(asked) >= 3

    poll = Poll(stop, every=4)
    for _ in range(11):
        poll()
    assert len(asked) == 2
    with pytest.raises(Interrupted):
        poll()
    Poll(None, every=1)()  # no check: never raises
    assert time_limit_check(None) is None
    check = time_limit_check(0.05)
    assert check is not None and not check()
    time.sleep(0.06)
    assert check()


def test_parsing_a_huge_problem_stops_at_the_deadline() -> None:
    domain = parse_domain(TRI_DOMAIN)
    text = tri_problem(3, links=150_000)  # 4 MB: several seconds to read and check
    t0 = time.perf_counter()
    with pytest.raises(Interrupted):
        parse_problem(text, "huge.pddl", domain, should_stop=time_limit_check(LIMIT))
    assert time.perf_counter() - t0 <= LIMIT + SLACK


def test_parsing_finishes_when_in_time() -> None:
    domain = parse_domain(TRI_DOMAIN, should_stop=time_limit_check(10.0))
    problem = parse_problem(tri_problem(3, 10), "p.pddl", domain, should_stop=time_limit_check(10))
    assert len(problem.init) == 13


def test_grounding_that_explodes_stops_at_the_deadline() -> None:
    domain = parse_domain(TRI_DOMAIN)
    problem = parse_problem(tri_problem(150), "p.pddl", domain)  # 3.4 M ground actions
    t0 = time.perf_counter()
    result = plan(domain, problem, time_limit=LIMIT)
    elapsed = time.perf_counter() - t0
    assert result.status == "time-limit" and result.phase == "grounding", result
    assert elapsed <= LIMIT + SLACK, elapsed


def _tri_task(items: int):  # noqa: ANN202
    domain = parse_domain(TRI_DOMAIN)
    return ground(domain, parse_problem(tri_problem(items), "p.pddl", domain))


def test_building_the_heuristic_over_a_million_operators_stops_at_the_deadline() -> None:
    task = _tri_task(20)  # 8,000 operators, repeated: a relaxed task of 1.2 M operators
    huge = dataclasses.replace(task, operators=task.operators * 150)
    t0 = time.perf_counter()
    with pytest.raises(Interrupted):
        make_state_heuristic("hadd", huge, time_limit_check(LIMIT))
    assert time.perf_counter() - t0 <= LIMIT + SLACK
    t0 = time.perf_counter()
    result = search_task(huge, heuristic="hff", time_limit=LIMIT)
    assert result.status == "time-limit" and result.phase == "heuristic", result
    assert time.perf_counter() - t0 <= LIMIT + SLACK


def test_building_the_successor_generator_stops_at_the_deadline() -> None:
    task = _tri_task(20)
    huge = dataclasses.replace(task, operators=task.operators * 150)
    t0 = time.perf_counter()
    result = search_task(huge, heuristic="goalcount", time_limit=LIMIT)
    assert result.status == "time-limit" and result.phase == "successors", result
    assert time.perf_counter() - t0 <= LIMIT + SLACK


def test_an_expansion_with_thousands_of_children_stops_at_the_deadline(monkeypatch) -> None:
    import lazytamp.planner.classical.planning as classical

    def slow_h(name, task, should_stop=None):  # noqa: ANN001, ANN202 - 1 ms per state
        def h(state) -> float:  # noqa: ANN001
            time.sleep(0.001)
            return 1.0

        return h

    monkeypatch.setattr(classical, "make_state_heuristic", slow_h)
    task = _tri_task(20)  # the root has 8,000 children: 8 s of h in one expansion
    t0 = time.perf_counter()
    result = search_task(task, heuristic="hadd", time_limit=LIMIT)
    elapsed = time.perf_counter() - t0
    assert result.status == "time-limit" and result.phase == "search", result
    assert elapsed <= LIMIT + SLACK, elapsed
