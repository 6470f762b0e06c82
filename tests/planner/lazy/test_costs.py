"""Action costs: ``(increase (total-cost) (Length ?x ?y))`` computed by the stream map's Python
function (or the initial values) makes A*'s g the sum of action costs, so costs change which
plan LAZY returns and the reported cost is the plan's; a cost of a not-yet-sampled object is 0
in search; a missing or failing cost function is named."""

from __future__ import annotations

import pytest

from lazytamp.planner.lazy.costs import ActionCosts, CostError
from lazytamp.planner.lazy.skeleton import GroundAction
from lazytamp.planner.pddlstream import PDDLProblem, PDDLStreamError, solve, to_problem

DOMAIN = """(define (domain roads)
  (:requirements :strips :action-costs)
  (:predicates (Road ?x ?y) (At ?x))
  (:action drive
    :parameters (?x ?y)
    :precondition (and (At ?x) (Road ?x ?y))
    :effect (and (At ?y) (not (At ?x)) (increase (total-cost) (Length ?x ?y))))
  (:action wait
    :parameters (?x)
    :precondition (At ?x)
    :effect (and (At ?x) (increase (total-cost) 0.5))))
"""

STREAMS = """(define (stream roads)
  (:function (Length ?x ?y) (Road ?x ?y)))
"""

START, VIA, GOAL = (0.0, 0.0), (5.0, 1.0), (10.0, 0.0)  # places: Python values
LENGTHS = {(START, GOAL): 10.0, (START, VIA): 2.0, (VIA, GOAL): 3.0}


def roads(stream_map: dict[str, object] | None = None, init_extra: tuple = ()) -> PDDLProblem:
    init = [("At", START), *(("Road", a, b) for a, b in LENGTHS), *init_extra]
    if stream_map is None:
        stream_map = {"length": lambda a, b: LENGTHS[(a, b)]}
    return PDDLProblem(DOMAIN, {}, STREAMS, stream_map, init, ("At", GOAL))


def test_costs_change_which_plan_astar_returns():
    plan, cost, _ = solve(roads(), max_time=20)
    assert plan is not None
    assert [a.args for a in plan] == [(START, VIA), (VIA, GOAL)]
    assert cost == 5.0  # the sum of the actions' costs

    plan, cost, _ = solve(roads(), max_time=20, unit_costs=True)
    assert plan is not None
    assert [a.args for a in plan] == [(START, GOAL)]  # with unit costs the one-step plan wins
    assert cost == 1.0


def test_initial_function_values_cost_as_the_python_function_does():
    values = tuple(("=", ("Length", a, b), v) for (a, b), v in LENGTHS.items())
    plan, cost, _ = solve(roads(stream_map={}, init_extra=values), max_time=20)
    assert plan is not None and len(plan) == 2 and cost == 5.0
    # an initial value wins over the function
    cheap = (("=", ("Length", START, GOAL), 1.0),)
    plan, cost, _ = solve(roads(init_extra=cheap), max_time=20)
    assert plan is not None and [a.args for a in plan] == [(START, GOAL)] and cost == 1.0


def test_a_cost_of_a_not_yet_sampled_object_is_zero_in_search():
    costs = ActionCosts.of(to_problem(roads()))
    start, goal = "@v0", "@v1"
    assert costs.search_cost(GroundAction("drive", (start, goal), ("?x", "?y"), ())) == 10.0
    assert costs.search_cost(GroundAction("drive", (start, "#o3"), ("?x", "?y"), ())) == 0.0
    assert costs.search_cost(GroundAction("wait", ("#o3",), ("?x",), ())) == 0.5


@pytest.mark.parametrize(
    ("stream_map", "message"),
    [
        ({}, "action 'drive' costs (length ...) at domain_pddl:7:63, but no Python function"),
        (
            {"length": lambda a, b: 1 / 0},
            "cost function length((0.0, 0.0), (10.0, 0.0)) raised ZeroDivisionError",
        ),
        ({"length": lambda a, b: -1.0}, "returned -1.0; expected a number >= 0"),
        ({"length": lambda a, b: "far"}, "returned 'far'; expected a number >= 0"),
    ],
)
def test_a_missing_or_failing_cost_function_is_named(stream_map, message):
    with pytest.raises((PDDLStreamError, CostError)) as e:
        solve(roads(stream_map=stream_map), max_time=5)
    assert message in str(e.value)
