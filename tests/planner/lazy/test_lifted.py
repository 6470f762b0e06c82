"""Compiled conjunctions (planner.lifted): same bindings, in the same order, as ``solve``."""

from __future__ import annotations

import random

import pytest

from lazytamp.planner.lazy.lifted import (
    DerivedEvaluator,
    compile_check,
    compile_condition,
    compile_forall_goals,
    compile_join,
    compile_rule,
    holds,
    solve,
    substitute,
)
from lazytamp.planner.pddl.model import And, Atom, Axiom, Exists, Not, Or, Parameter

OBJECTS = ("a", "b", "c", "d")


def _facts(rng: random.Random) -> dict[str, dict[tuple[str, ...], None]]:
    facts: dict[str, dict[tuple[str, ...], None]] = {}
    for pred, arity in (("p", 2), ("q", 1), ("r", 3), ("h", 0)):
        rows: dict[tuple[str, ...], None] = {}
        for _ in range(rng.randint(0, 8)):
            rows[tuple(rng.choice(OBJECTS) for _ in range(arity))] = None
        if rows or rng.random() < 0.5:
            facts[pred] = rows
    return facts


def _a(pred: str, *args: str) -> Atom:
    return Atom(pred, tuple(args))


JOINS = [
    And((_a("p", "?x", "?y"), _a("q", "?y"))),
    And((_a("p", "?x", "?x"), _a("r", "?x", "a", "?z"), _a("h"))),
    And((_a("p", "?x", "?y"), Not(_a("q", "?x")), Not(_a("=", "?x", "?y")))),
    And((_a("r", "?x", "?y", "?z"), _a("p", "?z", "?x"), _a("=", "?x", "?y"))),
    _a("p", "b", "?y"),
    And(()),
]


@pytest.mark.parametrize("cond", JOINS, ids=str)
def test_compiled_join_gives_solves_bindings_in_order(cond) -> None:
    node = compile_condition(cond)
    join = compile_join(node)
    assert join is not None
    rng = random.Random(1)
    for _ in range(200):
        facts = _facts(rng)
        want = [list(b.items()) for b in solve(node, {}, facts, OBJECTS)]
        assert [list(b.items()) for b in join(facts, {})] == want


def test_unsupported_conditions_do_not_compile() -> None:
    # a negated atom over a variable no positive atom binds ranges over the universe
    assert compile_join(compile_condition(Not(_a("q", "?x")))) is None
    assert compile_join(compile_condition(Or((_a("q", "?x"), _a("h"))))) is None
    # a derived rule whose head variable the body leaves unbound
    assert compile_rule(("?x", "?y"), compile_condition(_a("q", "?x"))) is None


def test_compiled_forall_goals_and_checks_match_solve() -> None:
    ante = compile_condition(And((_a("p", "?o", "?po"), Not(_a("=", "?o", "?b")))))
    cons = (("c", ("?t", "?o", "?po")), ("d", ("?b", "k")))
    fn = compile_forall_goals(("?o", "?po"), ante, cons, ("?b",))
    check_node = compile_condition(And((_a("q", "?b"), Not(_a("p", "?b", "?b")))))
    check = compile_check(check_node, ("?b",))
    assert fn is not None and check is not None
    rng = random.Random(2)
    for _ in range(200):
        facts = _facts(rng)
        binding = {"?b": rng.choice(OBJECTS), "?x": "a"}
        want = []
        for fb in solve(ante, {"?b": binding["?b"], "?x": "a"}, facts, OBJECTS):
            want.extend((p, substitute(a, fb)) for p, a in cons)
        got: list = []
        fn(binding, facts, {}, got)
        assert got == want
        assert check(binding, facts, {}) == holds(check_node, binding, facts, OBJECTS)


def test_compiled_derived_rules_match_the_generic_fixpoint() -> None:
    axioms = (
        Axiom(
            "on",
            (Parameter("?b"), Parameter("?r")),
            Exists((Parameter("?p"),), And((_a("r", "?b", "?p", "?r"), _a("p", "?b", "?p")))),
        ),
        Axiom("busy", (Parameter("?r"),), Exists((Parameter("?b"),), _a("on", "?b", "?r"))),
        # recursive: reach over p
        Axiom("reach", (Parameter("?x"), Parameter("?y")), _a("p", "?x", "?y")),
        Axiom(
            "reach",
            (Parameter("?x"), Parameter("?y")),
            Exists((Parameter("?z"),), And((_a("p", "?x", "?z"), _a("reach", "?z", "?y")))),
        ),
    )
    compiled = DerivedEvaluator(axioms)
    generic = DerivedEvaluator(axioms)
    generic._compiled = {}  # every rule through solve
    assert all(fn is not None for fn in compiled._compiled.values())
    rng = random.Random(3)
    for _ in range(100):
        facts = _facts(rng)
        a = {p: dict(rows) for p, rows in facts.items()}
        b = {p: dict(rows) for p, rows in facts.items()}
        compiled.evaluate(a, OBJECTS)
        generic.evaluate(b, OBJECTS)
        assert {p: list(r) for p, r in a.items()} == {p: list(r) for p, r in b.items()}
