"""Lifted evaluation of PDDL conditions over small sets of ground facts.

Paper, Section "Lazy Stream Instantiation in Skeleton Search": the LAZY successor
function grounds actions on the objects bound by the facts of the current state
rather than on a precomputed grounding (optimistic objects are created during the
search, so no grounding can be computed in advance).  This module is the lifted
machinery shared by the skeleton search (``lazytamp.planner.lazy.skeleton``) and the optimistic
relaxed problem (``lazytamp.planner.lazy.optimistic``):

* ``compile_condition`` turns a model ``Condition`` into negation normal form
  (tuples, cheap to interpret); ``solve`` enumerates the variable bindings that
  satisfy it against a fact base ``{predicate: set of argument tuples}``
  (a join over positive atoms, most-constrained first; negations, ``forall`` and
  unbound negated atoms are decided over a finite universe of objects);
* ``DerivedEvaluator`` evaluates derived predicates (axioms) per state as a
  lifted stratified fixpoint;
* ``compile_join``, ``compile_forall_goals``, ``compile_check`` and ``compile_rule``
  generate straight-line code for the conjunctions the successor function evaluates at
  every node, with the same results in the same order as ``solve``.

Variables are strings starting with ``?``; every other term is an object.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterator, Mapping, MutableMapping
from itertools import product
from typing import Any

from lazytamp.planner.codegen import define, fact_src, function_src, tuple_src
from lazytamp.planner.pddl.model import (
    And as AndCond,
)
from lazytamp.planner.pddl.model import (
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
    """Positive atoms first, greedily so that each shares variables with the ones before it:
    next, the atom with the most variables bound so far, then the fewest arguments, then the
    first given.  A ground atom's score never changes, so the ground atoms (all of a large
    goal) wait in one sorted queue and each step compares only the atoms with variables with
    its head: O(v^2 + g log g), not O((v + g)^2)."""
    atoms = [p for p in parts if _rank(p) == 0]
    rest = sorted((p for p in parts if _rank(p) != 0), key=_rank)
    lifted: list[tuple[int, CNode]] = []
    ground: list[tuple[int, CNode]] = []
    for i, a in enumerate(atoms):
        (lifted if any(t[:1] == "?" for t in a[2]) else ground).append((i, a))
    ground.sort(key=lambda ia: len(ia[1][2]))  # stable: the first given first among equals
    ordered: list[CNode] = []
    bound: set[str] = set()
    g = 0  # the head of the ground queue
    while lifted or g < len(ground):
        best_key: tuple[int, int, int] | None = None
        best = -1
        for k, (i, a) in enumerate(lifted):
            key = (sum(1 for t in a[2] if is_var(t) and t in bound), -len(a[2]), -i)
            if best_key is None or key > best_key:
                best_key, best = key, k
        if g < len(ground):
            i, a = ground[g]
            if best_key is None or (0, -len(a[2]), -i) > best_key:
                ordered.append(a)
                g += 1
                continue
        _, a = lifted.pop(best)
        ordered.append(a)
        bound.update(t for t in a[2] if is_var(t))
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
        unbound = sorted({t for t in tup if t[:1] == "?"})
        if unbound:
            for values in product(tuple(universe), repeat=len(unbound)):
                nb = dict(binding)
                nb.update(zip(unbound, values, strict=True))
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


def _test(node: CNode, binding: Binding, facts: FactBase) -> bool | None:
    """Whether an atom or negated atom whose variables ``binding`` binds all holds; None for
    any other part (one that may bind variables)."""
    kind = node[0]
    if kind != "atom" and kind != "natom":
        return None
    args = node[2]
    for t in args:
        if t[:1] == "?" and t not in binding:
            return None
    holds_ = _holds(node[1], substitute(args, binding), facts)
    return holds_ if kind == "atom" else not holds_


def _solve_and(
    parts: tuple[CNode, ...], i: int, binding: Binding, facts: FactBase, universe: Collection[str]
) -> Iterator[Binding]:
    # the parts that only test the binding are checked in a loop, not one generator each: a
    # conjunction of thousands of ground atoms (a large goal) stays within the recursion limit
    n = len(parts)
    while i < n:
        ok = _test(parts[i], binding, facts)
        if ok is None:
            break
        if not ok:
            return
        i += 1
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
    return rows is not None and tup in rows


def holds(node: CNode, binding: Binding, facts: FactBase, universe: Collection[str]) -> bool:
    for _ in solve(node, binding, facts, universe):
        return True
    return False


# ---------------------------------------------------------------- compiled conjunctions
#
# The successor function evaluates the same few conjunctions (an action's positive
# preconditions, the antecedents of its universal preconditions) at every node.  For
# conjunctions of positive atoms with (in)equality and negated atoms over bound variables,
# ``compile_join`` and ``compile_forall_goals`` generate straight-line Python (nested loops in
# the order ``solve`` uses, atoms matched through per-fact-base hash indexes on their bound
# arguments instead of scans).  Indexes keep the fact base's row order, so the bindings come
# out in exactly the order ``solve`` gives them.  Anything else compiles to None (callers then
# use ``solve``).

_EMPTY: tuple[()] = ()

FactIndex = dict[object, list[tuple[str, ...]]]  # rows of a predicate by their bound values
IndexCache = dict[tuple[str, tuple[int, ...]], FactIndex]  # one per fact base
GoalList = list[tuple[str, tuple[str, ...]]]  # (predicate, args) atoms
JoinFn = Callable[[FactBase, IndexCache], Iterator[Binding]]
ForallGoalsFn = Callable[[Binding, FactBase, IndexCache, GoalList], None]
CheckFn = Callable[[Binding, FactBase, IndexCache], bool]
RuleFn = Callable[[FactBase, dict[tuple[str, ...], None]], list[tuple[str, ...]]]


def fact_index(
    cache: IndexCache, facts: FactBase, pred: str, positions: tuple[int, ...]
) -> FactIndex:
    """Rows of ``pred`` grouped by their values at ``positions`` (row order kept), cached in
    ``cache`` (one cache per fact base)."""
    key = (pred, positions)
    d = cache.get(key)
    if d is None:
        d = {}
        rows = facts.get(pred) or _EMPTY
        if len(positions) == 1:
            i = positions[0]
            for r in rows:
                lst = d.get(r[i])
                if lst is None:
                    d[r[i]] = [r]
                else:
                    lst.append(r)
        else:
            for r in rows:
                k = tuple([r[i] for i in positions])
                lst = d.get(k)
                if lst is None:
                    d[k] = [r]
                else:
                    lst.append(r)
        cache[key] = d
    return d


class _CodeGen:
    def __init__(self, outer: dict[str, str]) -> None:
        self.env: dict[str, str] = dict(outer)  # variable -> Python expression
        self.pre: list[str] = []  # lines before the loops
        self.lines: list[str] = []
        self.depth = 1
        self.rows: dict[str, str] = {}
        self.n = 0
        self.open_test = False  # the last line is an ``if`` test with nothing after it yet

    def emit(self, line: str) -> None:
        self.lines.append("    " * self.depth + line)
        self.open_test = False

    def nest(self, line: str) -> None:
        self.emit(line)
        self.depth += 1

    def test(self, condition: str) -> None:
        """``if condition:`` around what follows; a test right after another one joins it
        (``if a and b:``), so a conjunction of many ground atoms (a large goal) stays one
        level deep instead of nesting past the compiler's limit of indentation."""
        if self.open_test:
            self.lines[-1] = self.lines[-1][:-1] + f" and {condition}:"
            return
        self.nest(f"if {condition}:")
        self.open_test = True

    def rows_of(self, pred: str) -> str:
        name = self.rows.get(pred)
        if name is None:
            name = self.rows[pred] = f"R{len(self.rows)}"
            self.pre.append(f"    {name} = kb.get({pred!r}) or EMPTY")
        return name

    def term(self, t: str) -> str | None:
        """The expression of a term: a constant, or a variable bound so far (None: unbound)."""
        if not is_var(t):
            return repr(t)
        return self.env.get(t)

    def terms(self, args: tuple[str, ...]) -> list[str] | None:
        """The expressions of ``args``; None if a variable is unbound."""
        out: list[str] = []
        for t in args:
            e = self.term(t)
            if e is None:
                return None
            out.append(e)
        return out

    def part(self, node: CNode) -> bool:
        kind = node[0]
        if kind == "true":
            return True
        if kind in ("atom", "natom") and node[1] == "=":
            a, b = self.term(node[2][0]), self.term(node[2][1])
            if a is None or b is None:
                return False
            self.test(f"{a} {'==' if kind == 'atom' else '!='} {b}")
            return True
        if kind == "natom":
            exprs = self.terms(node[2])
            if exprs is None:
                return False
            self.test(f"{tuple_src(exprs)} not in {self.rows_of(node[1])}")
            return True
        if kind != "atom":
            return False
        pred, args = node[1], node[2]
        rows = self.rows_of(pred)
        fixed: list[tuple[int, str]] = []
        free: dict[str, int] = {}
        repeats: list[tuple[int, int]] = []
        for i, t in enumerate(args):
            e = self.term(t)
            if e is not None:
                fixed.append((i, e))
            elif t in free:
                repeats.append((free[t], i))
            else:
                free[t] = i
        if not free:
            self.test(f"{tuple_src([e for _, e in fixed])} in {rows}")
            return True
        k = self.n
        self.n += 1
        row = f"t{k}"
        if not fixed:
            self.nest(f"for {row} in {rows}:")
        else:
            positions = tuple(i for i, _ in fixed)
            idx = f"I{k}"
            self.pre.append(f"    {idx} = None")
            self.emit(f"if {idx} is None:")
            self.emit(f"    {idx} = fact_index(cache, kb, {pred!r}, {positions!r})")
            key = fixed[0][1] if len(fixed) == 1 else tuple_src([e for _, e in fixed])
            self.nest(f"for {row} in {idx}.get({key}, EMPTY):")
        for v, i in free.items():
            name = f"v{len(self.env)}"
            self.emit(f"{name} = {row}[{i}]")
            self.env[v] = name
        for i, j in repeats:
            self.test(f"{row}[{i}] == {row}[{j}]")
        return True

    def source(self, header: str, tail: str = "return None") -> str:
        return function_src(header, [*self.pre, *self.lines, f"    {tail}"])


def _conj_parts(node: CNode) -> tuple[CNode, ...]:
    return node[1] if node[0] == "and" else (node,)


def _conjunction(
    node: CNode, outer_env: dict[str, str], pre: tuple[str, ...] = ()
) -> _CodeGen | None:
    """A code generator whose nested loops and tests enumerate the bindings of the conjunction
    ``node``: the ``outer_env`` variables are read from the binding ``b`` first, then ``pre``
    lines; None if the conjunction is ``false`` or has an unsupported part."""
    if node[0] == "false":
        return None
    gen = _CodeGen(outer_env)
    gen.pre.extend(f"    {e} = b[{v!r}]" for v, e in outer_env.items())
    gen.pre.extend(pre)
    for part in _conj_parts(node):
        if not gen.part(part):
            return None
    return gen


def _build(src: str, name: str) -> Callable[..., Any]:
    return define(src, name, {"EMPTY": _EMPTY, "fact_index": fact_index})


def compile_join(node: CNode) -> JoinFn | None:
    """``solve(node, {}, facts, universe)`` for a conjunction of positive atoms (and bound
    (in)equalities / negated atoms), as a generator ``f(facts, cache)``; None if unsupported."""
    gen = _conjunction(node, {})
    if gen is None:
        return None
    gen.emit("yield {" + ", ".join(f"{v!r}: {e}" for v, e in gen.env.items()) + "}")
    return _build(gen.source("def join(kb, cache):"), "join")


def compile_forall_goals(
    variables: tuple[str, ...],
    antecedent: CNode,
    consequents: tuple[tuple[str, tuple[str, ...]], ...],
    outer: tuple[str, ...],
) -> ForallGoalsFn | None:
    """Append to ``goals`` the consequents of ``(forall variables (imply antecedent (and
    consequents)))`` for every binding of the antecedent, in ``solve``'s order, as
    ``f(binding, facts, cache, goals)``.  ``outer`` are the free variables of the antecedent
    apart from ``variables`` (bound in ``binding``).  None if unsupported."""
    outer_env = {v: f"o{j}" for j, v in enumerate(outer) if v not in variables}
    gen = _conjunction(antecedent, outer_env)
    if gen is None:
        return None
    extra = 0
    for pred, args in consequents:
        exprs: list[str] = []
        for t in args:
            e = gen.term(t)
            if e is None:
                if t in variables:
                    e = repr(t)  # a quantified variable the antecedent leaves unbound
                else:
                    e = f"u{extra}"
                    extra += 1
                    gen.pre.append(f"    {e} = b.get({t!r}, {t!r})")
            exprs.append(e)
        gen.emit(f"append({fact_src(pred, exprs)})")
    gen.pre.insert(0, "    append = goals.append")
    return _build(gen.source("def forall_goals(b, kb, cache, goals):"), "forall_goals")


def compile_check(node: CNode, outer: tuple[str, ...]) -> CheckFn | None:
    """``holds(node, binding, facts, universe)`` as ``f(binding, facts, cache)`` for a supported
    conjunction whose free variables ``outer`` are bound in ``binding``; None if unsupported."""
    gen = _conjunction(node, {v: f"o{j}" for j, v in enumerate(outer)})
    if gen is None:
        return None
    gen.emit("return True")
    return _build(gen.source("def check(b, kb, cache):", "return False"), "check")


def compile_rule(head: tuple[str, ...], body: CNode) -> RuleFn | None:
    """One pass of a derived-predicate rule as ``f(facts, target) -> new heads``: the heads of
    the body's bindings (in ``solve`` order) not in ``target``.  The body may be an existential
    over a supported conjunction; None if unsupported or a head variable is left unbound."""
    parts = body
    if body[0] == "exists":
        if set(body[1]) & set(head):
            return None  # a quantified variable shadowing a head variable
        parts = body[2]
    pre = ("    cache = {}", "    new = []", "    append = new.append")
    gen = _conjunction(parts, {}, pre)
    if gen is None:
        return None
    terms = gen.terms(head)
    if terms is None:
        return None
    gen.emit(f"h = {tuple_src(terms)}")
    gen.emit("if h not in target:")
    gen.emit("    append(h)")
    return _build(gen.source("def rule(kb, target):", "return new"), "rule")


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
            if len(sub) == 1:  # the common case: extend each disjunct in place, not copy it
                for a in out:  # (copying made a conjunction of n atoms O(n^2))
                    a.extend(sub[0])
            else:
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
        self._compiled = {r: compile_rule(r[1], r[2]) for r in rules}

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
                for rule in stratum:
                    pred, head, body = rule
                    target = facts[pred]
                    fn = self._compiled.get(rule)
                    if fn is not None:
                        # same heads in the same first-occurrence order as the loop below
                        new = fn(facts, target)
                        if new:
                            target.update(dict.fromkeys(new))
                            changed = True
                        continue
                    new = []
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
