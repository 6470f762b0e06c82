"""LAZY refuses a PDDLStreamProblem whose initial facts or goal use a predicate the domain and
the stream file do not declare, or with the wrong arity, naming the fact; and a run whose search
is exhausted says which goal facts nothing can achieve."""

from __future__ import annotations

import pytest

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.pddl.model import And, Atom
from lazytamp.planner.samplers import from_fn
from lazytamp.planner.structs import LazyConfig
from tests.planner.pickplace_problem import atom, make_problem


def test_an_initial_fact_with_an_unknown_predicate_is_refused_by_name():
    problem = make_problem(1, locked=())
    problem.init = problem.init | {atom("atpoze", "b1", "p1")}
    with pytest.raises(ValueError, match=r"initial fact \(atpoze b1 p1\): unknown predicate"):
        lazy(problem, time_limit=5.0)


def test_a_mis_cased_predicate_gets_a_hint():
    problem = make_problem(1, locked=())
    problem.init = problem.init | {Atom("HandEmpty", ())}
    with pytest.raises(ValueError, match="'HandEmpty'.*lower-case"):
        lazy(problem, time_limit=5.0)


def test_an_initial_fact_of_the_wrong_arity_is_refused():
    problem = make_problem(1, locked=())
    problem.init = problem.init | {atom("block", "b1", "b2")}
    with pytest.raises(ValueError, match=r"\(block b1 b2\): predicate 'block' takes 1 argument"):
        lazy(problem, time_limit=5.0)


def test_a_goal_atom_with_an_unknown_predicate_is_refused():
    problem = make_problem(1, locked=(), goal=And((atom("on", "b1", "blue"), atom("ontop", "b1"))))
    with pytest.raises(ValueError, match=r"goal atom \(ontop b1\): unknown predicate 'ontop'"):
        lazy(problem, time_limit=5.0)


def test_stream_certified_predicates_in_the_init_are_accepted():
    problem = make_problem(1, locked=())
    # grasp is certified by sample-grasp: an initial grasp is a fact the problem may state
    problem.init = problem.init | {atom("grasp", "b1", "g0")}
    assert lazy(problem, time_limit=10.0).solved


def test_a_deferred_stream_the_stream_file_does_not_declare_is_refused_by_name():
    problem = make_problem(1, locked=())
    problem.deferred = frozenset({"plan-motoin"})
    with pytest.raises(ValueError, match=r"deferred stream\(s\) of .* stream file: plan-motoin"):
        lazy(problem, time_limit=5.0)


@pytest.mark.parametrize("search", ["bfs", "beam"])
def test_no_skeleton_names_the_goal_fact_nothing_achieves(search):
    # welding needs a weld spot, which only the stream weld-spot certifies, for weldable blocks:
    # with no weldable block (welded b1) is unreachable while (on b1 blue) is not
    goal = And((atom("on", "b1", "blue"), atom("welded", "b1")))
    problem = make_problem(1, locked=(), goal=goal)
    res = lazy(problem, LazyConfig(search=search, beam_width=2), time_limit=20.0)
    assert res.status == "no_skeleton"
    assert "achieves the goal fact(s) (welded b1), not even" in res.message
    assert "(on b1 blue)" not in res.message


def test_no_skeleton_with_levints_builds_the_relaxed_problem_to_say_why():
    problem = make_problem(1, locked=(), goal=atom("welded", "b1"))
    cfg = LazyConfig(priority="levints", search="beam", beam_width=1)
    res = lazy(problem, cfg, time_limit=20.0)
    assert res.status == "no_skeleton" and "goal fact(s) (welded b1)" in res.message


def test_a_reachable_goal_is_not_blamed():
    problem = make_problem(1, locked=(), weldable=("b1",), goal=atom("welded", "b1"))
    problem.stream_map["weld-spot"] = from_fn(lambda b: None)  # never a weld spot
    res = lazy(problem, LazyConfig(max_skeletons=None), time_limit=3.0)
    assert not res.solved and "not even in the optimistic" not in res.message
