"""Negated stream-certified atoms: PDDLStream's negated tests in LAZY's skeleton search.

Paper, Section "Lazy Stream Instantiation in Skeleton Search" (a skeleton's stream instances
are assumed to succeed during search and evaluated at refinement) and Section "Computation
Graph Keys" (Φ counts attempts and successes per instance key).  PDDLStream reads a negated
atom over a test's certified predicate, ``(not (CFree ?p1 ?p2))``, as a *negated test*: it
holds iff the test, evaluated on the bound values, fails (returns no output).  The rule
(``negated_test``): the predicate is certified by exactly one stream, a test (no outputs, no
``:rule``) whose certified facts mention all its inputs and feed no stream's ``:domain``;
anything else is a ``PDDLError`` at the atom's file:line:col (PDDLStream refuses a negated
stream with outputs, "Negated streams cannot have outputs", or one that certifies another
stream's domain, "can certify ... and thus cannot be negated", and negates only a predicate's
sole certifier).

Where the atom is used decides which test outcome a skeleton relies on:

* ``(not (P ...))`` as a conjunct of an action's precondition needs the test to *fail*: the
  skeleton plans the negated test ``~<test>`` (``negated_schema``: the test's inputs, domain
  and ``:fluents``, no outputs, certifying ``~P``), an instance whose CG key ``~<test>(...)`` is
  distinct from the test's, so Φ learns how often the negation held; refinement evaluates the
  test and the instance succeeds iff the test failed.  A ``P`` fact already known (initial, or
  certified earlier in the skeleton) makes the atom false at once.  So does ``(D ...)`` as a
  precondition conjunct, ``D`` derived by an axiom whose body negates a certified atom: the
  skeleton search inlines the body (``flatten_conjuncts``: existential variables renamed apart)
  and plans its conjuncts as the action's own; ``D`` derived by several axioms (a disjunction)
  gives the action one variant per axiom, each planning its own disjunct (the search chooses:
  a disjunct whose negated test fails at refinement leaves the others to other skeletons).
* ``(not (D ...))`` as a precondition conjunct, ``D`` a derived predicate whose body (a
  conjunction, under ``exists``) has a conjunct ``(not (P ...))``, is PDDLStream's ``Unsafe``
  pattern: ``not D`` holds iff for every binding of the body's other conjuncts ``P`` holds, i.e.
  the test *succeeds*.  ``negated_derived`` rewrites it into the universal precondition LAZY
  already plans (``(forall (vars) (imply (and rest) (P ...)))``): one positive test per matching
  binding (per other block on the table), under the test's own key.  A body with several
  negated conjuncts ``(not (P ...)) (not (Q ...))`` needs ``P or Q`` per binding: one instance
  of the disjunction of the tests (``disjunctive_schema``, ``<test>|<test>``, its own CG key),
  which refinement evaluates as the tests in order up to the first that succeeds (its
  ``:domain`` is both tests', so a disjunct whose test's domain cannot be certified is not
  planned as the other alone: sound, not complete there).  Several axioms: ``not D`` is every
  axiom's negation, one universal precondition per axiom, and the plain condition that its body
  does not hold for an axiom over no certified predicate.
* A goal that negates a certified atom, directly or through such a derived predicate, is the
  precondition of the skeleton search's last action (``lazytamp.planner.lazy.skeleton``,
  ``GOAL_ACTION``), planned like any action's and left out of the returned plan.
* A fluent test's facts hold in the state it is evaluated in only: its negated test is planned
  anew for each action (never closed by an earlier action's instance, nor made false by a fact
  certified in another state), its sampler receives the state's facts and Φ counts it under the
  key with them (``lazytamp.planner.lazy.fluents``); the same holds for the fluent test itself
  and for a disjunction of tests of which one is a fluent test.

h (``lazytamp.planner.lazy.optimistic``) ignores negative preconditions, so a negated
certified atom costs nothing there: optimistic, as a positive test's certified fact is.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from lazytamp.planner.lazy.cg import DISJUNCTION_SEPARATOR, disjunctive_stream, negated_stream
from lazytamp.planner.pddl.model import (
    And,
    Atom,
    Axiom,
    Condition,
    Exists,
    Forall,
    Imply,
    Location,
    Not,
    Or,
    Parameter,
    PDDLError,
    StreamSchema,
)

GoalAtom = tuple[str, tuple[str, ...]]
# (forall variables, antecedent, consequents): what ``SkeletonSpace`` plans as a universal
# precondition whose consequents are stream-certified atoms
ForallPattern = tuple[tuple[str, ...], Condition, tuple[GoalAtom, ...]]


def negated_test(
    streams: Sequence[StreamSchema], predicate: str, where: Location | None, context: str
) -> StreamSchema:
    """The test whose failure ``(not (predicate ...))`` asserts; a ``PDDLError`` at ``where``
    naming PDDLStream's reason when the predicate's certifiers make no negated test."""
    certifiers = [s for s in streams if any(a.predicate == predicate for a in s.certified)]
    head = f"{context}: (not ({predicate} ...)) is a negated test"
    if len(certifiers) != 1:
        names = ", ".join(s.name for s in certifiers)
        raise PDDLError(
            f"{head} only when one stream certifies {predicate}; {names} do (PDDLStream negates "
            "only a predicate's sole certifier)",
            where,
        )
    s = certifiers[0]
    if s.outputs:
        raise PDDLError(
            f"{head} only when a test certifies {predicate}: stream {s.name} has outputs "
            f"({' '.join(s.outputs)}) (PDDLStream: negated streams cannot have outputs)",
            where,
        )
    if s.rule:
        raise PDDLError(
            f"{head} only when a test certifies {predicate}: {s.name} is a :rule (it holds "
            "wherever its domain does)",
            where,
        )
    mine = {a.predicate for a in s.certified}
    feeds = [o.name for o in streams if any(a.predicate in mine for a in o.domain)]
    if feeds:
        raise PDDLError(
            f"{head}: stream {s.name} certifies the :domain of {', '.join(feeds)} (PDDLStream: a "
            "stream that can certify another's domain cannot be negated)",
            where,
        )
    for a in s.certified:
        if not set(s.inputs) <= set(a.args):
            raise PDDLError(
                f"{head}: ({a.predicate} ...) of stream {s.name} does not mention all its inputs "
                "(PDDLStream: negated streams must have certified facts including all inputs)",
                where,
            )
    return s


def negated_schema(test: StreamSchema) -> StreamSchema:
    """The negated test ``~<test>``: the test's inputs, domain and ``:fluents``, certifying ``~P``
    for each of its certified ``P`` (what the stream planner plans for a negated atom)."""
    return StreamSchema(
        negated_stream(test.name),
        test.inputs,
        test.domain,
        (),
        tuple(Atom(negated_stream(a.predicate), a.args, a.loc) for a in test.certified),
        test.loc,
        fluents=test.fluents,
    )


@dataclass(frozen=True)
class NegatedDerived:
    """``(not (D ...))`` for a derived ``D`` whose axioms' bodies negate certified atoms
    (``negated_derived``): one universal precondition per axiom that negates some, the
    disjunctions of tests they plan (``disjunctive_schema``; a body with one negated atom plans
    the test itself) and, per axiom that mentions no certified predicate, the plain condition
    that its body does not hold."""

    patterns: tuple[ForallPattern, ...]
    streams: tuple[StreamSchema, ...]
    conditions: tuple[Condition, ...]


def negated_derived(
    atom: Atom,
    axioms: Sequence[Axiom],
    certified: frozenset[str],
    streams: Sequence[StreamSchema],
    context: str,
    fresh: Iterator[int],
) -> NegatedDerived | None:
    """``(not atom)`` for a derived ``atom`` whose axioms' bodies negate certified atoms, as
    universal preconditions (module docstring); None when no body of ``atom``'s predicate
    negates one (a plain negated derived precondition).  ``not (A1 or A2 ...)`` is the
    conjunction of each axiom's negation."""
    mine = [ax for ax in axioms if ax.predicate == atom.predicate]
    if not any(negates_certified(ax.condition, certified) for ax in mine):
        return None
    patterns: list[ForallPattern] = []
    made: list[StreamSchema] = []
    conditions: list[Condition] = []
    for ax in mine:
        sub = {p.name: a for p, a in zip(ax.parameters, atom.args, strict=True)}
        variables: list[str] = []
        parts = list(flatten_conjuncts(ax.condition, sub, variables, fresh))
        negs = [p for p in parts if _negated_certified(p, certified)]
        rest = [p for p in parts if not _negated_certified(p, certified)]
        where = ax.loc or atom.loc
        if not negs and not any(predicates(p) & certified for p in parts):
            # a body over no certified predicate: its negation is checked like any condition
            body: Condition = And(tuple(parts))
            if variables:
                body = Exists(tuple(Parameter(v) for v in variables), body)
            conditions.append(Not(body, where))
            continue
        misplaced = [p for p in rest if not isinstance(p, Atom) and predicates(p) & certified]
        if not negs or misplaced:
            raise PDDLError(
                f"{context}: (not {atom}) with derived predicate {ax.predicate} whose body "
                "mentions stream-certified predicates: supported as a conjunction (under "
                "exists) with conjuncts (not (certified ...)) and the other certified atoms "
                "positive",
                where,
            )
        matched = {t for p in rest if isinstance(p, Atom) for t in p.args}
        tests: list[StreamSchema] = []
        for neg in negs:
            assert isinstance(neg, Not) and isinstance(neg.part, Atom)
            loose = [t for t in neg.part.args if t in variables and t not in matched]
            if loose:
                raise PDDLError(
                    f"{context}: (not {atom}): the body of {ax.predicate} leaves {neg.part}'s "
                    "existential variable(s) to no positive atom",
                    neg.loc or where,
                )
            tests.append(negated_test(streams, neg.part.predicate, neg.loc or where, context))
        atoms = [n.part for n in negs if isinstance(n, Not) and isinstance(n.part, Atom)]
        if len(atoms) == 1:
            goal: GoalAtom = (atoms[0].predicate, atoms[0].args)
        else:
            schema = disjunctive_schema(tests, [a.predicate for a in atoms])
            made.append(schema)
            goal = (schema.certified[0].predicate, tuple(t for a in atoms for t in a.args))
        patterns.append((tuple(variables), And(tuple(rest)), (goal,)))
    return NegatedDerived(tuple(patterns), tuple(made), tuple(conditions))


def disjunctive_schema(tests: Sequence[StreamSchema], predicates: Sequence[str]) -> StreamSchema:
    """The disjunction ``<test>|<test>...`` of ``tests`` (each certifying its ``predicates``
    entry): the tests' inputs and domains side by side (each test's variables renamed apart),
    certifying ``P|Q(args of P's atom..., args of Q's atom...)``, reading the tests' ``:fluents``
    together.  Refinement evaluates the tests in order on their inputs (the instance's, split by
    the tests' arities; a fluent test gets the state's facts on its own ``:fluents``) and
    succeeds at the first that succeeds; it fails when none does."""
    inputs: list[str] = []
    domain: list[Atom] = []
    args: list[str] = []
    for i, (test, pred) in enumerate(zip(tests, predicates, strict=True)):
        ren = {v: f"{v}{DISJUNCTION_SEPARATOR}{i}" for v in test.inputs}
        inputs.extend(ren[v] for v in test.inputs)
        domain.extend(
            Atom(a.predicate, tuple(ren.get(t, t) for t in a.args), a.loc) for a in test.domain
        )
        cert = next(a for a in test.certified if a.predicate == pred)
        args.extend(ren.get(t, t) for t in cert.args)
    fluents = dict.fromkeys(p for t in tests for p in t.fluents)
    return StreamSchema(
        disjunctive_stream([t.name for t in tests]),
        tuple(inputs),
        tuple(domain),
        (),
        (Atom(disjunctive_stream(predicates), tuple(args)),),
        tests[0].loc,
        fluents=tuple(fluents),
    )


def negates_certified(cond: Condition, certified: frozenset[str]) -> bool:
    """Whether ``cond`` has a negated atom over a certified predicate (a ``Not`` directly over
    such an atom, the form PDDLStream's negated tests take)."""
    if isinstance(cond, Not):
        return isinstance(cond.part, Atom) and cond.part.predicate in certified
    if isinstance(cond, (And, Or)):
        return any(negates_certified(p, certified) for p in cond.parts)
    if isinstance(cond, Imply):
        return negates_certified(cond.antecedent, certified) or negates_certified(
            cond.consequent, certified
        )
    if isinstance(cond, (Exists, Forall)):
        return negates_certified(cond.body, certified)
    return False


def _negated_certified(cond: Condition, certified: frozenset[str]) -> bool:
    return (
        isinstance(cond, Not) and isinstance(cond.part, Atom) and cond.part.predicate in certified
    )


def flatten_conjuncts(
    cond: Condition, sub: dict[str, str], variables: list[str], fresh: Iterator[int]
) -> Iterator[Condition]:
    """The conjuncts (of a derived predicate's body) of ``cond`` under ``sub``, existential variables renamed apart (added to
    ``variables``)."""
    if isinstance(cond, And):
        for p in cond.parts:
            yield from flatten_conjuncts(p, sub, variables, fresh)
    elif isinstance(cond, Exists):
        inner = dict(sub)
        for param in cond.parameters:
            name = f"?nd{next(fresh)}_{param.name[1:]}"
            inner[param.name] = name
            variables.append(name)
        yield from flatten_conjuncts(cond.body, inner, variables, fresh)
    else:
        yield substitute_condition(cond, sub)


def substitute_condition(cond: Condition, sub: dict[str, str]) -> Condition:
    """``cond`` with its free variables replaced by ``sub`` (quantified ones kept)."""
    if isinstance(cond, Atom):
        return Atom(cond.predicate, tuple(sub.get(a, a) for a in cond.args), cond.loc)
    if isinstance(cond, Not):
        return Not(substitute_condition(cond.part, sub), cond.loc)
    if isinstance(cond, (And, Or)):
        parts = tuple(substitute_condition(p, sub) for p in cond.parts)
        return And(parts, cond.loc) if isinstance(cond, And) else Or(parts, cond.loc)
    if isinstance(cond, Imply):
        return Imply(
            substitute_condition(cond.antecedent, sub),
            substitute_condition(cond.consequent, sub),
            cond.loc,
        )
    bound = {p.name for p in cond.parameters}
    inner = {k: v for k, v in sub.items() if k not in bound}
    body = substitute_condition(cond.body, inner)
    params: tuple[Parameter, ...] = cond.parameters
    return (
        Exists(params, body, cond.loc)
        if isinstance(cond, Exists)
        else Forall(params, body, cond.loc)
    )


def predicates(cond: Condition) -> set[str]:
    """The predicates a condition mentions."""
    if isinstance(cond, Atom):
        return {cond.predicate}
    if isinstance(cond, Not):
        return predicates(cond.part)
    if isinstance(cond, (And, Or)):
        out: set[str] = set()
        for p in cond.parts:
            out |= predicates(p)
        return out
    if isinstance(cond, Imply):
        return predicates(cond.antecedent) | predicates(cond.consequent)
    return predicates(cond.body)
