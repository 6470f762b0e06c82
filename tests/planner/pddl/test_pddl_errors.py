"""Malformed domains, problems and stream files: each error names the message and exact line:col."""

from __future__ import annotations

import pytest

from lazytamp.planner.pddl import PDDLError, parse_domain, parse_problem, parse_streams

DOMAIN = """(define (domain bw)
  (:requirements :strips :typing)
  (:types block)
  (:constants table - block)
  (:predicates (on ?x ?y - block) (clear ?x - block))
  (:action move
    :parameters (?b ?from ?to - block)
    :precondition (and (on ?b ?from) (clear ?b) (clear ?to))
    :effect (and (on ?b ?to) (not (on ?b ?from)) (clear ?from) (not (clear ?to)))))
"""

STREAM_DOMAIN = """(define (domain pick)
  (:predicates (conf ?q) (pose ?o ?p) (kin ?o ?p ?q) (atpose ?o ?p) (atconf ?q) (free ?q ?o ?p))
  (:functions (total-cost) (dist ?a ?b))
  (:action move :parameters (?q1 ?q2) :precondition (and (atconf ?q1) (conf ?q2))
    :effect (and (atconf ?q2) (not (atconf ?q1)) (increase (total-cost) (dist ?q1 ?q2)))))
"""

# (case id, text, message fragment, line, col)
DOMAIN_CASES = [
    ("empty", "  ; nothing\n", "unexpected end of file: expected '(define (domain", 2, 1),
    (
        "unclosed-paren",
        "(define (domain d)\n  (:predicates (p ?x)\n",
        "unbalanced parentheses: '(' opened at 2:3 is never closed",
        2,
        3,
    ),
    ("extra-close", "(define (domain d))\n  )", "')' without a matching '('", 2, 3),
    (
        "unclosed-action-hint",
        "(define (domain d) (:predicates (p))\n(:action a :effect (p)\n(:action b :effect (p)))",
        "the list opened at 2:1 is the likely culprit",
        1,
        1,
    ),
    ("not-define", "(domain d)", "expected 'define', found 'domain'", 1, 2),
    ("missing-name", "(define (domain))", "expected a domain name, found ')'", 1, 16),
    (
        "unknown-predicate",
        DOMAIN.replace("(clear ?b) (clear ?to))", "(clear ?b) (hold ?to))"),
        "unknown predicate 'hold' (arity 1) in action 'move'",
        8,
        50,
    ),
    (
        "arity",
        DOMAIN.replace("(on ?b ?from) (clear ?b)", "(on ?b) (clear ?b)"),
        "predicate 'on' has arity 2 but is used with 1 arguments in action 'move'",
        8,
        25,
    ),
    ("undefined-type", DOMAIN.replace("?to - block", "?to - blok"), "undefined type 'blok'", 7, 33),
    (
        "unbound-variable",
        DOMAIN.replace("(clear ?from) (not", "(clear ?frm) (not"),
        "unbound variable ?frm in action 'move'",
        9,
        57,
    ),
    (
        "unknown-constant",
        DOMAIN.replace("(clear ?b) (clear ?to)", "(clear ?b) (clear floor)"),
        "unknown constant 'floor' in action 'move'",
        8,
        56,
    ),
    (
        "duplicate-action",
        DOMAIN[: DOMAIN.rindex(")")] + "\n  (:action MOVE))\n",
        "duplicate action 'move'",
        10,
        12,
    ),
    (
        "unsupported-requirement",
        DOMAIN.replace(":typing)", ":typing :durative-actions)"),
        "unsupported requirement ':durative-actions'",
        2,
        34,
    ),
    (
        "unknown-requirement",
        DOMAIN.replace(":typing)", ":tpying)"),
        "unknown requirement ':tpying'",
        2,
        26,
    ),
    (
        "missing-effect-value",
        "(define (domain d) (:predicates (p))\n  (:action a :effect))",
        "expected a value after ':effect', found ')'",
        2,
        21,
    ),
    (
        "numeric-condition",
        "(define (domain d) (:functions (f))\n (:action a :precondition (< (f) 3)))",
        "numeric conditions are not supported",
        2,
        28,
    ),
    (
        "numeric-effect",
        "(define (domain d) (:functions (total-cost) (fuel))\n (:action a :effect (decrease (fuel) 1)))",
        "numeric effect 'decrease' is not supported",
        2,
        22,
    ),
    (
        "conditional-cost",
        "(define (domain d) (:predicates (p)) (:functions (total-cost))\n"
        " (:action a :effect (when (p) (increase (total-cost) 1))))",
        "must not be inside 'when' or 'forall'",
        2,
        32,
    ),
    (
        "derived-as-effect",
        "(define (domain d) (:predicates (p) (q))\n (:derived (q) (p))\n (:action a :effect (q)))",
        "derived predicate 'q' cannot be an effect of action 'a'",
        3,
        22,
    ),
    (
        "quantifier-scope",
        "(define (domain d) (:predicates (p ?x))\n (:action a :precondition (and (exists (?y) (p ?y)) (p ?y))))",
        "unbound variable ?y in action 'a'",
        2,
        56,
    ),
    (
        "duplicate-parameter",
        "(define (domain d) (:predicates (p ?x))\n (:action a :parameters (?x ?x) :effect (p ?x)))",
        "duplicate parameter ?x in action 'a'",
        2,
        29,
    ),
    (
        "unknown-section",
        "(define (domain d)\n  (:predicate (p)))",
        "unknown domain section ':predicate'",
        2,
        4,
    ),
    (
        "dangling-dash",
        "(define (domain d) (:types a -))",
        "expected a parent type after '-', found ')'",
        1,
        31,
    ),
    (
        "trailing-after-name",
        "(define (domain d extra))",
        "expected ')' after the domain name, found 'extra'",
        1,
        19,
    ),
    (
        "derived-extra",
        "(define (domain d) (:predicates (p) (q) (r))\n  (:derived (p) (q) (r)))",
        "expected ')' after the condition of derived predicate 'p', found '('",
        2,
        21,
    ),
    (
        "not-two-args",
        "(define (domain d) (:predicates (p) (q))\n (:action a :precondition (not (p) (q))))",
        "'not' takes exactly one condition, found 2",
        2,
        28,
    ),
    (
        "after-define",
        "(define (domain d) (:predicates (p)))\n(:action a :effect (p))",
        "unexpected '(' after the end of the domain definition",
        2,
        1,
    ),
    (
        "type-cycle",
        "(define (domain d) (:types a - b b - a))",
        "cyclic type hierarchy through 'a'",
        1,
        28,
    ),
]


@pytest.mark.parametrize(
    ("text", "message", "line", "col"),
    [c[1:] for c in DOMAIN_CASES],
    ids=[c[0] for c in DOMAIN_CASES],
)
def test_domain_errors(text: str, message: str, line: int, col: int) -> None:
    with pytest.raises(PDDLError) as info:
        parse_domain(text, "d.pddl")
    err = info.value
    assert message in err.message
    assert (err.location.file, err.location.line, err.location.col) == ("d.pddl", line, col), str(
        err
    )
    assert str(err).startswith(f"d.pddl:{line}:{col}: ")


PROBLEM = """(define (problem p1)
  (:domain bw)
  (:objects a b - block)
  (:init (on a b) (clear a))
  (:goal (and (on b a))))
"""

PROBLEM_CASES = [
    (
        "domain-mismatch",
        PROBLEM.replace("(:domain bw)", "(:domain blocks)"),
        "problem is for domain 'blocks' but the domain is 'bw'",
        2,
        12,
    ),
    (
        "unknown-object",
        PROBLEM.replace("(clear a)", "(clear c)"),
        "problem refers to unknown object 'c' in :init",
        4,
        26,
    ),
    (
        "unknown-goal-object",
        PROBLEM.replace("(on b a)", "(on b d)"),
        "problem refers to unknown object 'd' in the goal",
        5,
        21,
    ),
    (
        "init-predicate",
        PROBLEM.replace("(clear a)", "(free a)"),
        "unknown predicate 'free' (arity 1) in :init",
        4,
        20,
    ),
    (
        "init-arity",
        PROBLEM.replace("(on a b)", "(on a)"),
        "predicate 'on' has arity 2 but is used with 1 arguments in :init",
        4,
        11,
    ),
    ("object-type", PROBLEM.replace("a b - block", "a b - cube"), "undefined type 'cube'", 3, 19),
    (
        "duplicate-object",
        PROBLEM.replace("a b - block", "a b a - block"),
        "duplicate object 'a'",
        3,
        17,
    ),
    (
        "no-goal",
        PROBLEM.replace("  (:goal (and (on b a))))", ")"),
        "expected a '(:goal ...)' section",
        5,
        1,
    ),
    (
        "variable-in-init",
        PROBLEM.replace("(clear a)", "(clear ?a)"),
        "unbound variable ?a in :init",
        4,
        26,
    ),
    (
        "metric",
        PROBLEM.replace(
            "(:goal (and (on b a))))", "(:goal (on b a)) (:metric maximize (total-cost)))"
        ),
        "unsupported metric direction 'maximize'",
        5,
        29,
    ),
    (
        "eof-in-goal",
        PROBLEM.replace("(on b a))))", "(on b a)"),
        "'(' opened at 5:10 is never closed",
        5,
        10,
    ),
]


@pytest.mark.parametrize(
    ("text", "message", "line", "col"),
    [c[1:] for c in PROBLEM_CASES],
    ids=[c[0] for c in PROBLEM_CASES],
)
def test_problem_errors(text: str, message: str, line: int, col: int) -> None:
    domain = parse_domain(DOMAIN)
    with pytest.raises(PDDLError) as info:
        parse_problem(text, "p.pddl", domain)
    err = info.value
    assert message in err.message
    assert (err.location.line, err.location.col) == (line, col), str(err)


STREAM = """(define (stream pick)
  (:stream sample-kin
    :inputs (?o ?p)
    :domain (pose ?o ?p)
    :outputs (?q)
    :certified (and (conf ?q) (kin ?o ?p ?q))))
"""

STREAM_CASES = [
    (
        # a predicate the domain does not declare is the stream file's own: one arity throughout
        "stream-only-predicate-arity",
        STREAM.replace("(conf ?q)", "(config ?q)").replace("(pose ?o ?p)", "(config ?o ?p)"),
        "predicate 'config' is used with 1 arguments in :certified of stream 'sample-kin' but"
        " with 2 at stream.pddl:4:14 (it is not declared in the domain)",
        6,
        22,
    ),
    (
        "arity",
        STREAM.replace("(kin ?o ?p ?q)", "(kin ?o ?q)"),
        "predicate 'kin' has arity 3 but is used with 2 arguments",
        6,
        32,
    ),
    (
        "output-is-input",
        STREAM.replace(":outputs (?q)", ":outputs (?p)"),
        "output ?p of stream 'sample-kin' is also an input",
        5,
        15,
    ),
    (
        "duplicate-output",
        STREAM.replace(":outputs (?q)", ":outputs (?q ?q)"),
        "duplicate output ?q",
        5,
        18,
    ),
    (
        "domain-uses-output",
        STREAM.replace("(pose ?o ?p)", "(and (pose ?o ?p) (conf ?q))"),
        "variable ?q in :domain of stream 'sample-kin' is not an input",
        4,
        37,
    ),
    (
        "certified-free-var",
        STREAM.replace("(conf ?q)", "(conf ?z)"),
        "variable ?z in :certified of stream 'sample-kin' is not among the inputs or outputs",
        6,
        27,
    ),
    (
        "fluent-certified",
        STREAM.replace("(conf ?q)", "(atconf ?q)"),
        "certified fact on fluent predicate 'atconf'",
        6,
        22,
    ),
    (
        "negated-fact",
        STREAM.replace("(conf ?q)", "(not (conf ?q))"),
        "expected a fact '(predicate ?x ...)' in :certified of stream 'sample-kin', found 'not'",
        6,
        22,
    ),
    ("unknown-field", STREAM.replace(":domain", ":domian"), "unknown stream field ':domian'", 4, 5),
    (
        "function-arity",
        STREAM[: STREAM.rindex(")")] + "\n  (:function (dist ?a)))",
        "function 'dist' has arity 2 in the domain but 1 here",
        7,
        15,
    ),
    (
        "stream-only-function-arity",
        STREAM[: STREAM.rindex(")")]
        + "\n  (:function (distance ?a ?b))\n  (:function (distance ?a)))",
        "function 'distance' is used with 1 arguments in function 'distance' but with 2 at",
        8,
        15,
    ),
    (
        "duplicate-stream",
        STREAM[: STREAM.rindex(")")] + "\n  (:stream sample-kin :inputs ()))",
        "duplicate stream 'sample-kin'",
        7,
        12,
    ),
    (
        "wrong-header",
        STREAM.replace("(stream pick)", "(domain pick)"),
        "expected '(stream NAME)', found 'domain'",
        1,
        10,
    ),
]


@pytest.mark.parametrize(
    ("text", "message", "line", "col"),
    [c[1:] for c in STREAM_CASES],
    ids=[c[0] for c in STREAM_CASES],
)
def test_stream_errors(text: str, message: str, line: int, col: int) -> None:
    domain = parse_domain(STREAM_DOMAIN)
    with pytest.raises(PDDLError) as info:
        parse_streams(text, "stream.pddl", domain)
    err = info.value
    assert message in err.message
    assert (err.location.line, err.location.col) == (line, col), str(err)


def test_valid_fixtures_parse() -> None:
    """The fixtures above are valid before they are broken (so every case tests one fault)."""
    domain = parse_domain(DOMAIN)
    parse_problem(PROBLEM, domain=domain)
    parse_streams(STREAM, domain=parse_domain(STREAM_DOMAIN))


def test_missing_file_is_pddl_error(tmp_path) -> None:
    from lazytamp.planner.pddl import load_domain

    with pytest.raises(PDDLError, match="cannot read"):
        load_domain(tmp_path / "nope.pddl")


def test_load_functions_name_the_file(tmp_path) -> None:
    from lazytamp.planner.pddl import load_domain, load_problem, load_streams

    (tmp_path / "d.pddl").write_text(DOMAIN)
    (tmp_path / "p.pddl").write_text(PROBLEM.replace("(clear a)", "(clear z)"))
    (tmp_path / "s.pddl").write_text("(define (stream s)\n (:stream g :outputs (?x ?x)))")
    domain = load_domain(tmp_path / "d.pddl")
    assert domain.source == str(tmp_path / "d.pddl")
    with pytest.raises(PDDLError) as info:
        load_problem(tmp_path / "p.pddl", domain)
    assert str(info.value).startswith(
        f"{tmp_path / 'p.pddl'}:4:26: problem refers to unknown object 'z'"
    )
    with pytest.raises(PDDLError) as info:
        load_streams(tmp_path / "s.pddl")
    assert str(info.value) == f"{tmp_path / 's.pddl'}:2:26: duplicate output ?x in stream 'g'"
