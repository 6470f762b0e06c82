"""LAZY refuses a PDDLStreamProblem whose initial facts or goal use a predicate the domain and
the stream file do not declare, or with the wrong arity, naming the fact; and a run whose search
is exhausted says which goal facts nothing can achieve."""

from __future__ import annotations

import pytest

from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.pddl.model import And, Atom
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
