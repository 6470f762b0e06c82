"""The classical planner (lazytamp.planner.classical.planning): benchmark tasks checked by
the lifted plan checker, hand-made domains with known optimal plans, time limits, unsolvable
tasks."""

from __future__ import annotations

import pytest

from lazytamp.planner.classical.planning import plan
from lazytamp.planner.classical.validate import check_plan
from tests.planner.classical.benchmarks import DOMAINS, load_benchmark
from tests.planner.hand_domains import (
    BRIEFCASE_DOMAIN,
    BRIEFCASE_PROBLEM,
    DERIVED_DOMAIN,
    DERIVED_PROBLEM,
    QUANT_DOMAIN,
    QUANT_PROBLEM,
    ROADS_DOMAIN,
    ROADS_PROBLEM,
    load,
)


@pytest.mark.shared
@pytest.mark.parametrize("task", ["task01", "task02", "task03"])
@pytest.mark.parametrize("domain", DOMAINS)
def test_small_benchmark_tasks_are_solved_with_valid_plans(domain, task):
    d, p = load_benchmark(domain, task)
    result = plan(d, p, priority="gbfs", heuristic="hadd", time_limit=30)
    assert result.status == "solved"
    check = check_plan(d, p, result.plan)
    assert check.valid, check.message
    assert result.expansions >= 1 and result.generated >= result.expansions - 1


@pytest.mark.shared
@pytest.mark.parametrize(
    "domain, optimal", [("gripper", 11), ("blocks", 6), ("depot", 10), ("miconic", 4)]
)
def test_astar_hmax_finds_the_known_optimal_cost(domain, optimal):
    d, p = load_benchmark(domain, "task01")
    result = plan(d, p, priority="astar", heuristic="hmax", time_limit=30)
    assert result.cost == optimal
    assert check_plan(d, p, result.plan).valid


@pytest.mark.parametrize(
    "texts, optimal",
    [
        ((DERIVED_DOMAIN, DERIVED_PROBLEM), 4),
        ((BRIEFCASE_DOMAIN, BRIEFCASE_PROBLEM), 6),
        ((ROADS_DOMAIN, ROADS_PROBLEM), 7),
        ((QUANT_DOMAIN, QUANT_PROBLEM), 4),
    ],
)
@pytest.mark.parametrize("search", ["astar-hmax", "gbfs-hadd", "gbfs-hff", "beam-goalcount"])
def test_hand_domains_solved_and_astar_hmax_is_optimal(texts, optimal, search):
    d, p = load(*texts)
    if search == "beam-goalcount":
        result = plan(d, p, search="beam", beam_width=4, priority="gbfs", heuristic="goalcount")
    else:
        prio, h = search.split("-")
        result = plan(d, p, priority=prio, heuristic=h)
    assert result.status == "solved"
    check = check_plan(d, p, result.plan)
    assert check.valid, check.message
    assert check.cost == result.cost
    if search == "astar-hmax":
        assert result.cost == optimal
    else:
        assert result.cost >= optimal


def test_action_costs_steer_astar_away_from_the_short_expensive_plan():
    d, p = load(ROADS_DOMAIN, ROADS_PROBLEM)
    result = plan(d, p, priority="astar", heuristic="hmax")
    assert result.plan == ["(drive s x)", "(drive x y)", "(drive y t)"]
    # greedy on h_add goes for the one-step plan
    greedy = plan(d, p, priority="gbfs", heuristic="goalcount")
    assert greedy.plan == ["(drive s t)"] and greedy.cost == 10


def test_the_plan_checker_rejects_invalid_plans():
    d, p = load(BRIEFCASE_DOMAIN, BRIEFCASE_PROBLEM)
    good = plan(d, p, priority="astar", heuristic="hmax").plan
    assert check_plan(d, p, good).valid
    assert "precondition" in check_plan(d, p, good[1:] + good[:1]).message
    assert check_plan(d, p, good[:-1]).message == "goal not reached"
    assert not check_plan(d, p, ["(fly home office)"]).valid
    # without the conditional effect the documents stay home: moving alone is useless
    assert not check_plan(d, p, ["(move home office)", "(move office home)"]).valid


UNSOLVABLE = """
(define (problem bad) (:domain briefcase)
  (:objects home office - location d1 - portable)
  (:init (at-b home) (at d1 home))
  (:goal (and (at d1 office) (not (at-b office)) (not (at-b home)))))
"""


def test_unsolvable_task_is_exhausted():
    d, p = load(BRIEFCASE_DOMAIN, UNSOLVABLE)
    result = plan(d, p, priority="gbfs", heuristic="goalcount")
    assert result.plan is None and result.status == "exhausted"
    assert result.expansions > 0


@pytest.mark.shared
def test_time_limit_stops_the_search():
    d, p = load_benchmark("depot", "task07")
    result = plan(d, p, priority="astar", heuristic="hmax", time_limit=0.3)
    assert result.status == "time-limit" and result.plan is None
    assert result.seconds < 1.5
