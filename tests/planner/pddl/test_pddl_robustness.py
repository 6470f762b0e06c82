"""Randomly broken inputs only ever raise PDDLError with a location (never another exception)."""

from __future__ import annotations

import random
import re

import pytest
from test_pddl_fragment import FULL_DOMAIN, FULL_PROBLEM
from test_pddl_streams import DOMAIN as STREAM_DOMAIN
from test_pddl_streams import STREAMS

from lazytamp.planner.pddl import PDDLError, parse_domain, parse_problem, parse_streams

_TOKEN = re.compile(r"[()]|[^\s()]+")
_POOL = [
    "(", ")", "-", "?x", "and", "not", "either", "when", "forall", "exists", "=", "<",
    ":parameters", ":effect", ":precondition", "increase", "(total-cost)", "foo", "3",
    ":inputs", ":outputs", ":domain", ":certified", "(and)", "()", ":derived", "object",
]  # fmt: skip


def _mutate(text: str, rng: random.Random) -> str:
    for _ in range(rng.randint(1, 3)):
        spans = [m.span() for m in _TOKEN.finditer(text)]
        start, end = rng.choice(spans)
        op = rng.randrange(3)
        if op == 0:
            text = text[:start] + text[end:]
        elif op == 1:
            text = text[:start] + rng.choice(_POOL) + " " + text[start:]
        else:
            text = text[:start] + rng.choice(_POOL) + text[end:]
    return text


@pytest.mark.parametrize("kind", ["domain", "problem", "streams"])
def test_mutations_raise_only_located_pddl_errors(kind: str) -> None:
    rng = random.Random(20230529)
    domain = parse_domain(FULL_DOMAIN)
    stream_domain = parse_domain(STREAM_DOMAIN)
    source = {"domain": FULL_DOMAIN, "problem": FULL_PROBLEM, "streams": STREAMS}[kind]
    errors = 0
    for _ in range(600):
        text = _mutate(source, rng)
        try:
            if kind == "domain":
                parse_domain(text, "m.pddl")
            elif kind == "problem":
                parse_problem(text, "m.pddl", domain)
            else:
                parse_streams(text, "m.pddl", stream_domain)
        except PDDLError as exc:
            errors += 1
            assert exc.location is not None and exc.location.file == "m.pddl", str(exc)
            assert exc.location.line >= 1 and exc.location.col >= 1
    assert errors > 300  # most mutations break the text


def test_implicit_total_cost_as_pddlstream_writes_it() -> None:
    d = parse_domain(
        "(define (domain d) (:functions (dist ?a ?b))"
        " (:action a :parameters (?x ?y) :effect (increase (total-cost) (dist ?x ?y))))"
    )
    assert "total-cost" in d.functions and d.functions["total-cost"].parameters == ()


def test_deep_nesting_is_a_pddl_error() -> None:
    deep = "(not " * 5000 + "(p)" + ")" * 5000
    text = f"(define (domain d) (:predicates (p)) (:action a :precondition {deep}))"
    with pytest.raises(PDDLError, match="nested too deeply") as info:
        parse_domain(text, "deep.pddl")
    assert str(info.value.location) == "deep.pddl:1:1"
