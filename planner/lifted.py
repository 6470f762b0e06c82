"""Lifted evaluation of PDDL conditions over small sets of ground facts.

Paper, Section "Lazy Stream Instantiation in Skeleton Search": the LAZY successor
function grounds actions on the objects bound by the facts of the current state
rather than on a precomputed grounding (optimistic objects are created during the
search, so no grounding can be computed in advance).  This module is the lifted
machinery shared by the skeleton search (``planner.skeleton``) and the optimistic
relaxed problem (``planner.optimistic``):

* ``compile_condition`` turns a model ``Condition`` into negation normal form
  (tuples, cheap to interpret); ``solve`` enumerates the variable bindings that
  satisfy it against a fact base ``{predicate: set of argument tuples}``
  (a join over positive atoms, most-constrained first; negations, ``forall`` and
  unbound negated atoms are decided over a finite universe of objects);
* ``DerivedEvaluator`` evaluates derived predicates (axioms) per state as a
  lifted stratified fixpoint.

Variables are strings starting with ``?``; every other term is an object.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator, Mapping, MutableMapping
from itertools import product
from typing import Any

from planner.pddl.model import (
    And as AndCond,
)
from planner.pddl.model import (
    Atom,
    Axiom,
    Condition,
    Exists,
    Forall,
    Imply,
    Not,
    Or,
    PDDLError,
)

FactBase = Mapping[str, Collection[tuple[str, ...]]]
Binding = dict[str, str]

# Compiled (negation normal form) condition nodes, as tuples:
#   ("atom", pred, args)        ("natom", pred, args)
#   ("and", parts)              ("or", parts)
#   ("exists", vars, body)      ("none", vars, negated_body)   # forall = no counterexample
#   ("true",)                   ("false",)
CNode = tuple[Any, ...]
TRUE_NODE: CNode = ("true",)
FALSE_NODE: CNode = ("false",)


def is_var(term: str) -> bool:
    return term[:1] == "?"


def substitute(args: tuple[str, ...], binding: Mapping[str, str]) -> tuple[str, ...]:
    return tuple(binding.get(a, a) if a[:1] == "?" else a for a in args)


def compile_condition(cond: Condition, negated: bool = False) -> CNode:
    """Negation normal form of a model condition (Imply and Forall eliminated)."""
    if isinstance(cond, Atom):
        return ("natom" if negated else "atom", cond.predicate, tuple(cond.args))
    if isinstance(cond, Not):
        return compile_condition(cond.part, not negated)
    if isinstance(cond, AndCond):
        parts = [compile_condition(p, negated) for p in cond.parts]
        return _mk("or" if negated else "and", parts)
    if isinstance(cond, Or):
        parts = [compile_condition(p, negated) for p in cond.parts]
        return _mk("and" if negated else "or", parts)
    if isinstance(cond, Imply):
        # a -> c  ==  (not a) or c
        return compile_condition(Or((Not(cond.antecedent), cond.consequent)), negated)
    if isinstance(cond, Exists):
        names = tuple(p.name for p in cond.parameters)
        if negated:
            return ("none", names, compile_condition(cond.body, False))
        return ("exists", names, compile_condition(cond.body, False))
    if isinstance(cond, Forall):
        names = tuple(p.name for p in cond.parameters)
        if negated:
            return ("exists", names, compile_condition(cond.body, True))
        return ("none", names, compile_condition(cond.body, True))
    raise TypeError(f"unsupported condition {cond!r}")


def _mk(kind: str, parts: list[CNode]) -> CNode:
    if kind == "and":
        flat: list[CNode] = []
        for p in parts:
            if p == TRUE_NODE:
                continue
            if p == FALSE_NODE:
                return FALSE_NODE
            flat.extend(p[1] if p[0] == "and" else (p,))
        if not flat:
            return TRUE_NODE
        if len(flat) == 1:
            return flat[0]
        return ("and", tuple(_order(flat)))
    flat = []
    for p in parts:
        if p == FALSE_NODE:
            continue
        if p == TRUE_NODE:
            return TRUE_NODE
        flat.extend(p[1] if p[0] == "or" else (p,))
    if not flat:
        return FALSE_NODE
    if len(flat) == 1:
        return flat[0]
    return ("or", tuple(flat))


def _rank(node: CNode) -> int:
    kind = node[0]
    if kind == "atom":
        return 1 if node[1] == "=" else 0
    if kind in ("exists", "or", "and"):
        return 2
    return 3  # negations and universals last: their variables are bound by then


def _order(parts: list[CNode]) -> list[CNode]:
    """Positive atoms first, greedily so that each shares variables with the ones before it."""
    atoms = [p for p in parts if _rank(p) == 0]
    rest = sorted((p for p in parts if _rank(p) != 0), key=_rank)
    ordered: list[CNode] = []
    bound: set[str] = set()
    while atoms:
        best = max(
            atoms,
            key=lambda a: (sum(1 for t in a[2] if is_var(t) and t in bound), -len(a[2])),
        )
        atoms.remove(best)
        ordered.append(best)
        bound.update(t for t in best[2] if is_var(t))
    return ordered + rest


def node_vars(node: CNode) -> set[str]:
    """Free variables of a compiled condition."""
    kind = node[0]
    if kind in ("atom", "natom"):
        return {t for t in node[2] if is_var(t)}
    if kind in ("and", "or"):
        out: set[str] = set()
        for p in node[1]:
            out |= node_vars(p)
        return out
    if kind in ("exists", "none"):
        return node_vars(node[2]) - set(node[1])
    return set()


def solve(
    node: CNode, binding: Binding, facts: FactBase, universe: Collection[str]
) -> Iterator[Binding]:
    """Yield every extension of ``binding`` (to the free variables of ``node``) that satisfies it.

    Positive atoms bind variables by matching ``facts``; a negated atom, an equality or a
    universal whose variables are still unbound is decided over ``universe``.
    Bindings may repeat when several witnesses of an existential exist.
    """
    kind = node[0]
    if kind == "atom":
        pred, args = node[1], node[2]
        if pred == "=":
            a = binding.get(args[0], args[0]) if is_var(args[0]) else args[0]
            b = binding.get(args[1], args[1]) if is_var(args[1]) else args[1]
            va, vb = is_var(a), is_var(b)
            if not va and not vb:
                if a == b:
                    yield binding
            elif va and vb:
                for o in universe:
                    nb = dict(binding)
                    nb[a] = o
                    nb[b] = o
                    yield nb
            else:
                nb = dict(binding)
                if va:
                    nb[a] = b
                else:
                    nb[b] = a
                yield nb
            return
        tup = substitute(args, binding)
        rows = facts.get(pred)
        if not rows:
            return
        free = [i for i, t in enumerate(tup) if t[:1] == "?"]
        if not free:
            if tup in rows:
                yield binding
            return
        fixed = [(i, t) for i, t in enumerate(tup) if t[:1] != "?"]
        for row in rows:
            ok = True
            for i, t in fixed:
                if row[i] != t:
                    ok = False
                    break
            if not ok:
                continue
            nb = dict(binding)
            for i in free:
                v = tup[i]
                old = nb.get(v)
                if old is None:
                    nb[v] = row[i]
                elif old != row[i]:
                    ok = False
                    break
            if ok:
                yield nb
        return
    if kind == "natom":
        pred, args = node[1], node[2]
        tup = substitute(args, binding)
        free = sorted({t for t in tup if t[:1] == "?"})
        if free:
            for values in product(tuple(universe), repeat=len(free)):
                nb = dict(binding)
                nb.update(zip(free, values, strict=True))
                if _holds(pred, substitute(tup, nb), facts) is False:
                    yield nb
            return
        if not _holds(pred, tup, facts):
            yield binding
        return
    if kind == "and":
        yield from _solve_and(node[1], 0, binding, facts, universe)
        return
    if kind == "or":
        for part in node[1]:
            yield from solve(part, binding, facts, universe)
        return
    if kind == "exists":
        qvars = node[1]
        inner = {k: v for k, v in binding.items() if k not in qvars}
        seen: set[tuple[tuple[str, str], ...]] = set()
        for nb in solve(node[2], inner, facts, universe):
            out = {k: v for k, v in nb.items() if k not in qvars}
            for k in qvars:
                if k in binding:
                    out[k] = binding[k]
            sig = tuple(sorted(out.items()))
            if sig not in seen:
                seen.add(sig)
                yield out
        return
    if kind == "none":
        qvars = node[1]
        inner = {k: v for k, v in binding.items() if k not in qvars}
        body = node[2]
        # Quantified variables not bound by a positive atom of the counterexample body
        # range over the universe (done inside solve through natom / equality).
        for _ in solve(body, inner, facts, universe):
            return
        yield binding
        return
    if kind == "true":
        yield binding
        return
    if kind == "false":
        return
    raise ValueError(f"unknown condition node {kind!r}")


def _solve_and(
    parts: tuple[CNode, ...], i: int, binding: Binding, facts: FactBase, universe: Collection[str]
) -> Iterator[Binding]:
    if i == len(parts):
        yield binding
        return
    if i == len(parts) - 1:
        yield from solve(parts[i], binding, facts, universe)
        return
    for nb in solve(parts[i], binding, facts, universe):
        yield from _solve_and(parts, i + 1, nb, facts, universe)


def _holds(pred: str, tup: tuple[str, ...], facts: FactBase) -> bool:
    if pred == "=":
        return tup[0] == tup[1]
    rows = facts.get(pred)
    return bool(rows) and tup in rows


def holds(node: CNode, binding: Binding, facts: FactBase, universe: Collection[str]) -> bool:
    for _ in solve(node, binding, facts, universe):
        return True
    return False


def positive_disjuncts(node: CNode) -> list[list[tuple[str, tuple[str, ...]]]]:
    """Delete relaxation of a condition: a DNF over its positive atoms (negations and universals dropped).

    Existential variables stay as variables (they are bound by the atoms they occur in).
    Used to build relaxed operators for the optimistic problem.
    """
    kind = node[0]
    if kind == "atom":
        return [[(node[1], node[2])]]
    if kind == "and":
        out: list[list[tuple[str, tuple[str, ...]]]] = [[]]
        for p in node[1]:
            sub = positive_disjuncts(p)
            out = [a + b for a in out for b in sub]
        return out
    if kind == "or":
        res: list[list[tuple[str, tuple[str, ...]]]] = []
        for p in node[1]:
            res.extend(positive_disjuncts(p))
        return res
    if kind == "exists":
        return positive_disjuncts(node[2])
    if kind == "false":
        return []
    return [[]]  # natom, none, true: optimistically satisfied


def conjunction_node(atoms: list[tuple[str, tuple[str, ...]]]) -> CNode:
    return _mk("and", [("atom", p, a) for p, a in atoms])


class DerivedEvaluator:
    """Derived predicates evaluated per state: a lifted, stratified fixpoint.

    Paper, Section "Background: PDDL and PDDLStream" (PDDL's derived predicates).  Strata
    follow negative dependencies between derived predicates; within a stratum the rules
    are applied until no new fact appears.
    """

    def __init__(self, axioms: tuple[Axiom, ...]) -> None:
        self.derived = frozenset(ax.predicate for ax in axioms)
        rules: list[tuple[str, tuple[str, ...], CNode]] = []
        for ax in axioms:
            head = tuple(p.name for p in ax.parameters)
            rules.append((ax.predicate, head, compile_condition(ax.condition)))
        self.strata = self._stratify(rules)

    def _stratify(
        self, rules: list[tuple[str, tuple[str, ...], CNode]]
    ) -> list[list[tuple[str, tuple[str, ...], CNode]]]:
        level = {p: 0 for p in self.derived}
        deps: dict[str, list[tuple[str, bool]]] = {p: [] for p in self.derived}
        for pred, _, body in rules:
            for q, neg in _literals(body, False):
                if q in self.derived:
                    deps[pred].append((q, neg))
        for _ in range(len(level) + 1):
            changed = False
            for p, ds in deps.items():
                for q, neg in ds:
                    need = level[q] + (1 if neg else 0)
                    if level[p] < need:
                        level[p] = need
                        changed = True
            if not changed:
                break
        else:
            cyc = sorted(p for p in level if level[p] > len(level))
            raise PDDLError(
                "derived predicates are not stratified (a cycle through negation): "
                + ", ".join(cyc or sorted(level))
            )
        n = max(level.values(), default=-1) + 1
        strata: list[list[tuple[str, tuple[str, ...], CNode]]] = [[] for _ in range(n)]
        for r in rules:
            strata[level[r[0]]].append(r)
        return strata

    def evaluate(
        self,
        facts: MutableMapping[str, dict[tuple[str, ...], None]],
        universe: Collection[str],
    ) -> None:
        """Add the derived facts to ``facts`` (predicate -> {args: None}) in place.

        Dicts rather than sets keep the iteration order, hence results, run-independent.
        """
        for stratum in self.strata:
            for pred, _, _ in stratum:
                facts.setdefault(pred, {})
            changed = True
            while changed:
                changed = False
                for pred, head, body in stratum:
                    target = facts[pred]
                    new: list[tuple[str, ...]] = []
                    for b in solve(body, {}, facts, universe):
                        h = tuple(b.get(v, v) if is_var(v) else v for v in head)
                        if any(is_var(t) for t in h):
                            # a head variable not bound by the body ranges over the universe
                            free = sorted({t for t in h if is_var(t)})
                            for vals in product(tuple(universe), repeat=len(free)):
                                m = dict(zip(free, vals, strict=True))
                                g = substitute(h, m)
                                if g not in target:
                                    new.append(g)
                        elif h not in target:
                            new.append(h)
                    if new:
                        target.update(dict.fromkeys(new))
                        changed = True


def _literals(node: CNode, neg: bool) -> Iterator[tuple[str, bool]]:
    kind = node[0]
    if kind == "atom":
        yield node[1], neg
    elif kind == "natom":
        yield node[1], not neg
    elif kind in ("and", "or"):
        for p in node[1]:
            yield from _literals(p, neg)
    elif kind == "exists":
        yield from _literals(node[2], neg)
    elif kind == "none":
        yield from _literals(node[2], not neg)
