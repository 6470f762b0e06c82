"""Grounding: a lifted PDDL domain and problem into a grounded (propositional) task.

Paper, Section "Background: PDDL and PDDLStream": the logical states are sets of
ground facts and the transition function T applies ground actions.  This module
instantiates the lifted ``ActionSchema`` / ``Axiom`` model of
``lazytamp.planner.pddl.model`` into ``GroundOperator`` and ``GroundAxiom`` objects over
integer fact ids.  ``ground`` runs the three steps below (``_normalise``, ``_reachability``,
then ``_Instantiator``'s operators, axioms and goal).

Method (as in Fast Downward's translator and pyperplan, but over the lifted
model rather than the full cross-product):

1. **Normalisation.**  Every condition (preconditions, effect conditions, axiom
   bodies, the goal) is put into negation normal form and then disjunctive normal
   form: ``imply`` becomes ``or``; ``exists`` variables become extra free variables
   of the rule (for preconditions: extra parameters of the ground operator, which is
   still named after the schema's own parameters); ``forall`` over the finite,
   typed object set expands into a conjunction.  One ground operator is made per
   disjunct (same action name).  Conditional effects with a disjunctive condition
   become one conditional effect per disjunct.  Each disjunct is a Datalog rule: an
   action's precondition derives a fact of an auxiliary predicate (its instances), an add
   effect is derived from that fact and its condition, an axiom from its body.  A goal
   that is not one ground conjunction becomes the derived fact ``(__goal)`` with one rule
   per disjunct, in a stratum above every derived predicate.
2. **Relaxed reachability.**  A Datalog fixpoint over the positive literals only
   (negative literals are ignored: an over-approximation), evaluated semi-naively:
   each newly reached fact triggers the rules whose body mentions its predicate,
   joined against the facts reached so far.  Action instances are facts of
   auxiliary predicates, so effects and axioms only fire for reachable actions.
3. **Instantiation.**  Every reachable action instance becomes a ground operator;
   static predicates (in no effect, not derived) are evaluated away, equality is
   decided on the binding, negative literals on facts that are never reached are
   dropped (always true), and ``(increase (total-cost) X)`` gives the cost.  Every
   reachable binding of an axiom rule becomes a ground axiom in its stratum.  A goal
   that cannot be reached is the never-true fact ``(__false)``.

Costs follow Fast Downward: when the problem has a ``:metric``, the schema's cost
(0 when it has none); otherwise every operator costs 1.
"""

from __future__ import annotations

import itertools
import time
from collections import defaultdict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

from lazytamp.planner.deadline import Poll, StopCheck
from lazytamp.planner.pddl.model import (
    OBJECT_TYPE,
    ActionSchema,
    And,
    Atom,
    Condition,
    Domain,
    EffectLiteral,
    Exists,
    Forall,
    FunctionTerm,
    Imply,
    Location,
    Not,
    NumericConstant,
    Or,
    Parameter,
    PDDLError,
    Problem,
)

GOAL_PREDICATE = "__goal"
FALSE_PREDICATE = "__false"
MAX_DNF_SIZE = 20000

# ---------------------------------------------------------------------------
# The grounded task


@dataclass(frozen=True)
class ConditionalEffect:
    """``(when cond effect)`` grounded: fires when ``cond`` holds and ``cond_neg`` is false."""

    cond: tuple[int, ...]
    cond_neg: tuple[int, ...]
    add: tuple[int, ...]
    delete: tuple[int, ...]


@dataclass(frozen=True)
class GroundOperator:
    """A ground action: positive / negative preconditions, effects, cost (paper: a ∈ A)."""

    name: str  # IPC form: "(action arg ...)"
    action: str
    args: tuple[str, ...]
    pre: tuple[int, ...]
    pre_neg: tuple[int, ...]
    add: tuple[int, ...]
    delete: tuple[int, ...]
    cond_effects: tuple[ConditionalEffect, ...] = ()
    cost: float = 1.0


@dataclass(frozen=True)
class GroundAxiom:
    """A ground derived-predicate rule ``head <- pos ∧ ¬neg`` in stratum ``stratum``."""

    head: int
    pos: tuple[int, ...]
    neg: tuple[int, ...]
    stratum: int


@dataclass
class GroundTask:
    """The propositional task: fact ids, initial state, goal, operators, axioms."""

    name: str
    facts: list[Atom]  # fact id -> ground atom
    fact_index: dict[Atom, int]
    init: frozenset[int]  # basic (non-derived) facts true initially
    goal: tuple[int, ...]
    goal_neg: tuple[int, ...]
    operators: list[GroundOperator]
    axioms: list[GroundAxiom] = field(default_factory=list)
    derived: frozenset[int] = frozenset()  # ids of derived facts
    num_strata: int = 0
    static_facts: frozenset[Atom] = frozenset()
    use_costs: bool = False
    seconds: float = 0.0  # time spent grounding

    @property
    def num_facts(self) -> int:
        return len(self.facts)

    def fact_name(self, fact: int) -> str:
        return str(self.facts[fact])


# ---------------------------------------------------------------------------
# Normalisation into DNF

Lit = tuple[bool, str, tuple[str, ...]]  # (positive, predicate, args)
Conj = tuple[tuple[Parameter, ...], tuple[Lit, ...]]  # (extra variables, literals)
Fact = tuple[str, tuple[str, ...]]  # (predicate, args): a rule's atom or a reached fact
Pair = tuple[str, str]  # the two terms of an (in)equality
Binding = dict[str, str]  # variable -> object


def _is_var(term: str) -> bool:
    return term.startswith("?")


def _subst_condition(c: Condition, sub: Binding) -> Condition:
    if isinstance(c, Atom):
        return Atom(c.predicate, tuple(sub.get(a, a) for a in c.args), c.loc)
    if isinstance(c, Not):
        return Not(_subst_condition(c.part, sub), c.loc)
    if isinstance(c, And):
        return And(tuple(_subst_condition(p, sub) for p in c.parts), c.loc)
    if isinstance(c, Or):
        return Or(tuple(_subst_condition(p, sub) for p in c.parts), c.loc)
    if isinstance(c, Imply):
        return Imply(
            _subst_condition(c.antecedent, sub), _subst_condition(c.consequent, sub), c.loc
        )
    if isinstance(c, Exists | Forall):
        inner = {k: v for k, v in sub.items() if k not in {p.name for p in c.parameters}}
        return type(c)(c.parameters, _subst_condition(c.body, inner), c.loc)
    raise TypeError(f"not a condition: {c!r}")


class _Normaliser:
    """Turns conditions into DNF over a fixed, typed object universe."""

    def __init__(self, universe: _Universe, poll: Poll | None = None) -> None:
        self.universe = universe
        self.counter = 0
        self.poll = poll if poll is not None else Poll(None)

    def fresh(self, p: Parameter) -> Parameter:
        self.counter += 1
        return Parameter(f"{p.name}#{self.counter}", p.type, p.loc)

    def objects(self, type_name: str) -> tuple[str, ...]:
        return self.universe.objects(type_name)

    def dnf(self, c: Condition, negated: bool = False) -> list[Conj]:
        out = self._dnf(c, negated)
        return [d for d in (_simplify(conj) for conj in out) if d is not None]

    def _product(self, parts: list[list[Conj]], loc: Location | None) -> list[Conj]:
        result: list[Conj] = [((), ())]
        for part in parts:
            if len(result) * len(part) > MAX_DNF_SIZE:
                raise PDDLError(
                    f"condition too large after normalisation (more than {MAX_DNF_SIZE} "
                    "disjuncts from disjunctions / quantifiers)",
                    loc,
                )
            result = [(p1 + p2, l1 + l2) for p1, l1 in result for p2, l2 in part]
            result = [d for d in (_simplify(conj) for conj in result) if d is not None]
        return result

    def _dnf(self, c: Condition, negated: bool) -> list[Conj]:
        if isinstance(c, Atom):
            if c.predicate == "=" and not any(map(_is_var, c.args)):
                holds = c.args[0] == c.args[1]
                return [((), ())] if holds != negated else []
            return [((), ((not negated, c.predicate, c.args),))]
        if isinstance(c, Not):
            return self._dnf(c.part, not negated)
        if isinstance(c, And | Or):
            conjunctive = isinstance(c, And) != negated
            parts = [self._dnf(p, negated) for p in c.parts]
            if conjunctive:
                return self._product(parts, c.loc)
            return [d for part in parts for d in part]
        if isinstance(c, Imply):
            if not negated:  # ¬a ∨ b
                return self._dnf(c.antecedent, True) + self._dnf(c.consequent, False)
            return self._product(
                [self._dnf(c.antecedent, False), self._dnf(c.consequent, True)], c.loc
            )
        if isinstance(c, Exists | Forall):
            existential = isinstance(c, Exists) != negated
            if existential:
                fresh = [self.fresh(p) for p in c.parameters]
                body = _subst_condition(
                    c.body, {p.name: f.name for p, f in zip(c.parameters, fresh, strict=True)}
                )
                return [(tuple(fresh) + ps, ls) for ps, ls in self._dnf(body, negated)]
            domains = [self.objects(p.type) for p in c.parameters]
            parts = []
            for combo in itertools.product(*domains):
                self.poll()
                sub = {p.name: o for p, o in zip(c.parameters, combo, strict=True)}
                parts.append(self._dnf(_subst_condition(c.body, sub), negated))
            return self._product(parts, c.loc)
        raise TypeError(f"not a condition: {c!r}")


def _simplify(conj: Conj) -> Conj | None:
    """Drop duplicate literals; None when the conjunction is contradictory."""
    params, lits = conj
    seen: dict[Fact, bool] = {}
    out: list[Lit] = []
    for lit in lits:
        key = (lit[1], lit[2])
        if key in seen:
            if seen[key] != lit[0]:
                return None
            continue
        seen[key] = lit[0]
        out.append(lit)
    return params, tuple(out)


# ---------------------------------------------------------------------------
# Relaxed reachability (semi-naive Datalog over positive literals)


@dataclass
class _Rule:
    """``head <- body ∧ eqs ∧ neqs`` over typed ``variables``."""

    variables: dict[str, str]  # var -> type
    body: list[Fact]  # positive atoms
    eqs: list[Pair]
    neqs: list[Pair]
    head: Fact


class _Facts:
    """Reached facts with per-(predicate, position, value) indexes, for joins."""

    def __init__(self) -> None:
        self.by_pred: dict[str, list[tuple[str, ...]]] = defaultdict(list)
        self.index: dict[tuple[str, int, str], list[tuple[str, ...]]] = defaultdict(list)

        self.members: set[Fact] = set()

    def add(self, pred: str, args: tuple[str, ...]) -> None:
        self.members.add((pred, args))
        self.by_pred[pred].append(args)
        for i, a in enumerate(args):
            self.index[(pred, i, a)].append(args)


class _Joiner:
    def __init__(self, universe: _Universe, poll: Poll | None = None) -> None:
        self.universe = universe
        self.poll = poll if poll is not None else Poll(None)  # the deadline, in the joins

    def _ok_type(self, var_type: str, obj: str) -> bool:
        if var_type == OBJECT_TYPE:
            return True
        return obj in self.universe.members(var_type)

    @staticmethod
    def constraints_ok(rule: _Rule, b: Binding) -> bool:
        for x, y in rule.eqs:
            x = b.get(x, x) if _is_var(x) else x
            y = b.get(y, y) if _is_var(y) else y
            if not _is_var(x) and not _is_var(y) and x != y:
                return False
        for x, y in rule.neqs:
            x = b.get(x, x) if _is_var(x) else x
            y = b.get(y, y) if _is_var(y) else y
            if not _is_var(x) and not _is_var(y) and x == y:
                return False
        return True

    def unify(
        self, rule: _Rule, args: tuple[str, ...], values: tuple[str, ...], b: Binding
    ) -> Binding | None:
        if len(args) != len(values):
            return None
        nb: Binding | None = None
        for a, v in zip(args, values, strict=True):
            if _is_var(a):
                cur = b.get(a) if nb is None else nb.get(a)
                if cur is None:
                    if not self._ok_type(rule.variables.get(a, OBJECT_TYPE), v):
                        return None
                    if nb is None:
                        nb = dict(b)
                    nb[a] = v
                elif cur != v:
                    return None
            elif a != v:
                return None
        return dict(b) if nb is None else nb

    def join(
        self,
        rule: _Rule,
        atoms: list[Fact],
        b: Binding,
        facts: _Facts,
    ) -> Iterator[Binding]:
        if atoms:
            # atoms whose arguments are all bound are membership tests
            open_atoms: list[Fact] = []
            members = facts.members
            for atom in atoms:
                pred, args = atom
                ground_args: list[str] = []
                for a in args:
                    value = b.get(a) if a[0] == "?" else a
                    if value is None:
                        open_atoms.append(atom)
                        break
                    ground_args.append(value)
                else:
                    if (pred, tuple(ground_args)) not in members:
                        return
            atoms = open_atoms
        if not atoms:
            unbound = [v for v in rule.variables if v not in b]
            domains = [self.universe.objects(rule.variables[v]) for v in unbound]
            poll = self.poll
            for combo in itertools.product(*domains):
                poll()
                full = dict(b)
                full.update(zip(unbound, combo, strict=True))
                if self.constraints_ok(rule, full):
                    yield full
            return
        # choose the atom with the smallest candidate list
        best_i, best_cands = 0, None
        for i, (pred, args) in enumerate(atoms):
            cands: Sequence[tuple[str, ...]] = facts.by_pred.get(pred, ())
            for pos, a in enumerate(args):
                val = b.get(a) if _is_var(a) else a
                if val is not None:
                    lst = facts.index.get((pred, pos, val), ())
                    if len(lst) < len(cands):
                        cands = lst
            if best_cands is None or len(cands) < len(best_cands):
                best_i, best_cands = i, cands
            if not cands:
                return
        assert best_cands is not None  # atoms is not empty
        pred, args = atoms[best_i]
        rest = atoms[:best_i] + atoms[best_i + 1 :]
        poll = self.poll
        for values in best_cands:  # facts do not change during a join
            poll()
            nb = self.unify(rule, args, values, b)
            if nb is None or not self.constraints_ok(rule, nb):
                continue
            yield from self.join(rule, rest, nb, facts)


def _reachability(rules: list[_Rule], init: set[Fact], joiner: _Joiner) -> _Facts:
    """Step 2: every fact the rules derive from ``init``, each reached fact joined once
    against the facts reached before it (semi-naive evaluation)."""
    facts = _Facts()
    seen: set[Fact] = set()
    queue: list[Fact] = []

    def emit(rule: _Rule, b: Binding) -> None:
        pred, args = rule.head
        fact = (pred, tuple(b.get(a, a) if _is_var(a) else a for a in args))
        if fact not in seen:
            seen.add(fact)
            queue.append(fact)

    for fact in sorted(init):
        if fact not in seen:
            seen.add(fact)
            queue.append(fact)
    triggers: dict[str, list[tuple[_Rule, int]]] = defaultdict(list)
    for rule in rules:
        if not rule.body:
            for binding in joiner.join(rule, [], {}, facts):
                emit(rule, binding)
        for i, (pred, _) in enumerate(rule.body):
            triggers[pred].append((rule, i))
    head = 0
    poll = joiner.poll
    while head < len(queue):
        poll()
        pred, values = queue[head]
        head += 1
        facts.add(pred, values)
        for rule, i in triggers.get(pred, ()):
            b = joiner.unify(rule, rule.body[i][1], values, {})
            if b is None or not joiner.constraints_ok(rule, b):
                continue
            rest = rule.body[:i] + rule.body[i + 1 :]
            for full in joiner.join(rule, rest, b, facts):
                emit(rule, full)
    return facts


# ---------------------------------------------------------------------------
# The typed object universe and the strata of derived predicates


def type_closure(domain: Domain, problem: Problem) -> dict[str, tuple[str, ...]]:
    """Objects (problem objects and domain constants) of each type, subtypes included."""
    objects = dict(domain.constants)
    objects.update(problem.objects)
    parents = dict(domain.types)
    result: dict[str, list[str]] = defaultdict(list)
    for obj, typ in objects.items():
        for name in _type_names(typ):
            seen: set[str] = set()
            t: str | None = name
            while t is not None and t not in seen:
                seen.add(t)
                result[t].append(obj)
                t = parents.get(t, OBJECT_TYPE if t != OBJECT_TYPE else None)
    all_objects = tuple(objects)
    out = {t: tuple(dict.fromkeys(v)) for t, v in result.items()}
    out[OBJECT_TYPE] = all_objects
    return out


def _type_names(typ: str) -> list[str]:
    """A type or an ``(either t1 t2)`` union, in whichever spelling the model uses."""
    t = typ.strip()
    if t.startswith("(either") and t.endswith(")"):
        return t[len("(either") : -1].split()
    if t.startswith("either ") or t.startswith("either:"):
        return t[len("either") :].replace(":", " ").split()
    return [t]


class _Universe:
    """The finite typed object universe of one problem (``either`` unions included)."""

    def __init__(self, objects_of_type: dict[str, tuple[str, ...]]) -> None:
        self._objects = dict(objects_of_type)
        self._members: dict[str, frozenset[str]] = {}

    def objects(self, typ: str) -> tuple[str, ...]:
        objs = self._objects.get(typ)
        if objs is None:
            names = _type_names(typ)
            objs = tuple(dict.fromkeys(o for n in names for o in self._objects.get(n, ())))
            self._objects[typ] = objs
        return objs

    def members(self, typ: str) -> frozenset[str]:
        m = self._members.get(typ)
        if m is None:
            m = self._members[typ] = frozenset(self.objects(typ))
        return m


def _stratify(domain: Domain) -> dict[str, int]:
    """Stratum of each derived predicate (negation only on strictly lower strata)."""
    derived = domain.derived_predicates
    deps: list[tuple[str, str, bool, Location | None]] = []  # (head, body, negative, loc)

    def collect(head: str, c: Condition, negated: bool, loc: Location | None) -> None:
        if isinstance(c, Atom):
            if c.predicate in derived:
                deps.append((head, c.predicate, negated, c.loc or loc))
        elif isinstance(c, Not):
            collect(head, c.part, not negated, loc)
        elif isinstance(c, And | Or):
            for p in c.parts:
                collect(head, p, negated, loc)
        elif isinstance(c, Imply):
            collect(head, c.antecedent, not negated, loc)
            collect(head, c.consequent, negated, loc)
        elif isinstance(c, Exists):
            collect(head, c.body, negated, loc)
        elif isinstance(c, Forall):
            # ∀x φ is ¬∃x ¬φ: both polarities meet the body; an expanded forall keeps the
            # body's own polarity, which is what the DNF uses
            collect(head, c.body, negated, loc)

    for ax in domain.axioms:
        collect(ax.predicate, ax.condition, False, ax.loc)
    stratum = {p: 0 for p in derived}
    limit = len(derived) + 1
    changed = True
    while changed:
        changed = False
        for head, body, negative, loc in deps:
            need = stratum[body] + (1 if negative else 0)
            if stratum[head] < need:
                stratum[head] = need
                changed = True
                if need > limit:
                    raise PDDLError(
                        f"derived predicates are not stratifiable: '{head}' depends negatively "
                        f"on itself through '{body}'",
                        loc,
                    )
    return stratum


# ---------------------------------------------------------------------------
# Step 1: the task as Datalog rules (actions, effects, axioms, goal)


@dataclass
class _EffectItem:
    variables: dict[str, str]  # effect-level variables (forall + condition's exists)
    cond: tuple[Lit, ...]
    atom: Atom
    negated: bool


@dataclass
class _Variant:
    """One disjunct of an action's precondition: a ground operator per reached instance."""

    schema: ActionSchema
    variables: dict[str, str]
    lits: tuple[Lit, ...]
    effects: list[_EffectItem]
    pred: str  # auxiliary predicate of its instances


AxiomRule = tuple[_Rule, tuple[Lit, ...], int]  # the rule, its literals, its stratum


@dataclass
class _Program:
    """The normalised task: the rules of relaxed reachability and what instantiation reads."""

    rules: list[_Rule] = field(default_factory=list)
    variants: list[_Variant] = field(default_factory=list)
    axiom_rules: list[AxiomRule] = field(default_factory=list)
    goal_dnf: list[Conj] = field(default_factory=list)
    simple_goal: bool = False  # one ground conjunction: the goal is its literals, no axiom


def _split(lits: tuple[Lit, ...]) -> tuple[list[Fact], list[Pair], list[Pair]]:
    """A conjunction's positive atoms, equalities and disequalities."""
    pos = [(p, a) for positive, p, a in lits if positive and p != "="]
    eqs = [(a[0], a[1]) for positive, p, a in lits if positive and p == "="]
    neqs = [(a[0], a[1]) for positive, p, a in lits if not positive and p == "="]
    return pos, eqs, neqs


def _rule(variables: dict[str, str], lits: tuple[Lit, ...], head: Fact) -> _Rule:
    pos, eqs, neqs = _split(lits)
    return _Rule(variables, pos, eqs, neqs, head)


def _variables(*groups: tuple[Parameter, ...]) -> dict[str, str]:
    return {p.name: p.type for group in groups for p in group}


def _normalise_action(schema: ActionSchema, norm: _Normaliser, program: _Program) -> None:
    """One variant per disjunct of the precondition; its instances are facts of an auxiliary
    predicate, and each add effect is a rule whose body holds that fact."""
    for params, lits in norm.dnf(schema.precondition):
        variables = _variables(schema.parameters, params)
        pred = f"__action{len(program.variants)}"
        head = (pred, tuple(variables))
        program.rules.append(_rule(variables, lits, head))
        effects = [
            item
            for eff in schema.effects
            for item in _normalise_effect(eff, variables, head, norm, program.rules)
        ]
        program.variants.append(_Variant(schema, variables, lits, effects, pred))


def _normalise_effect(
    eff: EffectLiteral,
    variables: dict[str, str],
    action: Fact,
    norm: _Normaliser,
    rules: list[_Rule],
) -> list[_EffectItem]:
    """One effect item per disjunct of the effect's condition (its ``forall`` variables
    renamed apart); an add effect also becomes the rule ``atom <- action ∧ condition``."""
    ren = {p.name: norm.fresh(p) for p in eff.parameters}
    sub = {k: v.name for k, v in ren.items()}
    atom = Atom(eff.atom.predicate, tuple(sub.get(a, a) for a in eff.atom.args))
    cond = _subst_condition(eff.condition, sub)
    items: list[_EffectItem] = []
    for cparams, clits in norm.dnf(cond):
        evars = _variables(tuple(ren.values()), cparams)
        items.append(_EffectItem(evars, clits, atom, eff.negated))
        if not eff.negated:
            cpos, ceqs, cneqs = _split(clits)
            body = [action, *cpos]
            rules.append(
                _Rule({**variables, **evars}, body, ceqs, cneqs, (atom.predicate, atom.args))
            )
    return items


def _normalise_axioms(
    domain: Domain, strata: dict[str, int], norm: _Normaliser, program: _Program
) -> None:
    """One rule per disjunct of each derived predicate's body, in the predicate's stratum."""
    for ax in domain.axioms:
        head = (ax.predicate, tuple(_variables(ax.parameters)))
        for params, lits in norm.dnf(ax.condition):
            rule = _rule(_variables(ax.parameters, params), lits, head)
            program.rules.append(rule)
            program.axiom_rules.append((rule, lits, strata[ax.predicate]))


def _normalise_goal(
    goal: Condition, strata: dict[str, int], norm: _Normaliser, program: _Program
) -> None:
    """A ground conjunction stays the goal; any other goal becomes the derived fact
    ``(__goal)`` with one axiom per disjunct, in a stratum above every derived predicate."""
    program.goal_dnf = goal_dnf = norm.dnf(goal)
    program.simple_goal = (
        len(goal_dnf) == 1
        and not goal_dnf[0][0]
        and not any(_is_var(a) for _, _, args in goal_dnf[0][1] for a in args)
    )
    if program.simple_goal:
        return
    goal_stratum = max(strata.values(), default=-1) + 1
    for params, lits in goal_dnf:
        rule = _rule(_variables(params), lits, (GOAL_PREDICATE, ()))
        program.rules.append(rule)
        program.axiom_rules.append((rule, lits, goal_stratum))


def _normalise(
    domain: Domain, problem: Problem, norm: _Normaliser, strata: dict[str, int]
) -> _Program:
    """Step 1: actions, effects, axioms and the goal in DNF, as Datalog rules."""
    program = _Program()
    for schema in domain.actions:
        _normalise_action(schema, norm, program)
    _normalise_axioms(domain, strata, norm, program)
    _normalise_goal(problem.goal, strata, norm, program)
    return program


# ---------------------------------------------------------------------------
# Step 3: instantiation over the reached facts

GroundLits = tuple[tuple[int, ...], tuple[int, ...]]  # (positive ids, negative ids)


@dataclass
class _EffectPlan:
    """How one effect item is instantiated: directly (``simple``) or by a join."""

    item: _EffectItem
    rule: _Rule  # the item's variables and (dis)equalities
    body: list[Fact]  # the positive atoms of its condition
    simple: bool  # no variables of its own and no condition


def _effect_plans(var: _Variant) -> list[_EffectPlan]:
    plans = []
    for eff in var.effects:
        cpos, eqs, neqs = _split(eff.cond)
        erule = _Rule({**var.variables, **eff.variables}, [], eqs, neqs, ("", ()))
        plans.append(_EffectPlan(eff, erule, cpos, not eff.variables and not eff.cond))
    return plans


def _action_cost(schema: ActionSchema, b: Binding, problem: Problem) -> float:
    """The schema's ``(increase (total-cost) X)`` under ``b`` when the problem has a
    ``:metric`` (0 without one), else 1."""
    if problem.metric is None:
        return 1.0
    c = schema.cost
    if c is None:
        return 0.0
    if isinstance(c, NumericConstant):
        if c.value < 0:
            raise PDDLError(
                f"action '{schema.name}': negative cost {c.value:g}; "
                "action costs must be non-negative",
                schema.loc,
            )
        return float(c.value)
    if isinstance(c, FunctionTerm):
        key = (c.name, tuple(b.get(a, a) for a in c.args))
        if key not in problem.init_numeric:
            raise PDDLError(
                f"action '{schema.name}': no value for ({' '.join((c.name, *key[1]))}) "
                "in the problem's :init",
                c.loc or schema.loc,
            )
        value = float(problem.init_numeric[key])
        if value < 0:
            raise PDDLError(
                f"action '{schema.name}': negative cost {value:g} of "
                f"({' '.join((c.name, *key[1]))}); action costs must be non-negative",
                c.loc or schema.loc,
            )
        return value
    raise PDDLError(f"unsupported cost expression {c!r}", schema.loc)


class _Instantiator:
    """Fact ids for the reached fluent facts, then ground operators, axioms and the goal.

    Static predicates are evaluated on the initial state, equality on the binding; a positive
    literal on a fact that is never reached makes the rule false, a negative one is dropped.
    """

    def __init__(
        self,
        domain: Domain,
        problem: Problem,
        init_atoms: set[Fact],
        facts: _Facts,
        joiner: _Joiner,
    ) -> None:
        self.problem = problem
        self.init_atoms = init_atoms
        self.facts = facts
        self.joiner = joiner
        self.derived = domain.derived_predicates
        self.fluent = set(domain.fluent_predicates) | set(self.derived) | {GOAL_PREDICATE}
        self.fact_list: list[Atom] = []
        self.fact_index: dict[Atom, int] = {}
        self._ids: dict[Fact, int] = {}
        self.reached: set[Fact] = set()
        for pred, lst in facts.by_pred.items():
            if pred.startswith("__action"):
                continue
            for args in lst:
                self.reached.add((pred, args))
                if pred in self.fluent:
                    self.fact_id(pred, args)

    def fact_id(self, pred: str, args: tuple[str, ...]) -> int:
        key = (pred, args)
        fid = self._ids.get(key)
        if fid is None:
            atom = Atom(pred, args)
            fid = self._ids[key] = self.fact_index[atom] = len(self.fact_list)
            self.fact_list.append(atom)
        return fid

    def ground_lits(self, lits: tuple[Lit, ...], b: Binding) -> GroundLits | None:
        """The literals under ``b`` as (positive ids, negative ids); None when false."""
        pos: list[int] = []
        neg: list[int] = []
        for positive, pred, args in lits:
            gargs = tuple(b.get(a, a) for a in args)
            if pred == "=":
                if (gargs[0] == gargs[1]) != positive:
                    return None
                continue
            if pred not in self.fluent:
                if ((pred, gargs) in self.init_atoms) != positive:
                    return None
                continue
            key = (pred, gargs)
            if positive:
                if key not in self.reached:
                    return None
                pos.append(self.fact_id(pred, gargs))
            elif key in self.reached:
                neg.append(self.fact_id(pred, gargs))
        return tuple(sorted(set(pos))), tuple(sorted(set(neg)))

    def operators(self, variants: list[_Variant]) -> list[GroundOperator]:
        """One operator per reached instance of each variant (identical ones once)."""
        operators: list[GroundOperator] = []
        seen: set[tuple[str, GroundLits, tuple[int, ...], tuple[int, ...], tuple[object, ...]]]
        seen = set()
        for var in variants:
            names = list(var.variables)
            schema_params = [p.name for p in var.schema.parameters]
            plans = _effect_plans(var)
            poll = self.joiner.poll
            for values in self.facts.by_pred.get(var.pred, ()):
                poll()
                b = dict(zip(names, values, strict=True))
                pre = self.ground_lits(var.lits, b)
                if pre is None:
                    continue
                add, delete, cond = self._effects(plans, b, pre)
                args = tuple(b[p] for p in schema_params)
                name = f"({' '.join((var.schema.name, *args))})"
                key = (name, pre, add, delete, cond)
                if key in seen:
                    continue
                seen.add(key)
                cost = _action_cost(var.schema, b, self.problem)
                operators.append(
                    GroundOperator(
                        name, var.schema.name, args, pre[0], pre[1], add, delete, cond, cost
                    )
                )
        return operators

    def _effects(
        self, plans: list[_EffectPlan], b: Binding, pre: GroundLits
    ) -> tuple[tuple[int, ...], tuple[int, ...], tuple[ConditionalEffect, ...]]:
        """The add list, delete list and conditional effects of one operator.

        An effect whose condition the precondition already implies is unconditional; one whose
        condition contradicts the precondition is dropped; deleting a never-reached fact is
        dropped; an add and a delete of the same fact leave the add (add-after-delete).
        """
        adds: list[int] = []
        dels: list[int] = []
        conds: dict[GroundLits, tuple[list[int], list[int]]] = {}
        for plan in plans:
            eff = plan.item
            if plan.simple:
                key = (eff.atom.predicate, tuple([b.get(a, a) for a in eff.atom.args]))
                if eff.negated:
                    if key in self.reached:
                        dels.append(self.fact_id(*key))
                else:
                    adds.append(self.fact_id(*key))
                continue
            for eb in self.joiner.join(plan.rule, plan.body, b, self.facts):
                cond = self.ground_lits(eff.cond, eb)
                if cond is None:
                    continue
                key = (eff.atom.predicate, tuple(eb.get(a, a) for a in eff.atom.args))
                if eff.negated and key not in self.reached:
                    continue  # deleting a fact that is never true
                fid = self.fact_id(*key)
                cpos_ids = tuple(f for f in cond[0] if f not in pre[0])
                cneg_ids = tuple(f for f in cond[1] if f not in pre[1])
                if set(cpos_ids) & set(pre[1]) or set(cneg_ids) & set(pre[0]):
                    continue  # condition contradicts the precondition
                if not cpos_ids and not cneg_ids:
                    (dels if eff.negated else adds).append(fid)
                else:
                    slot = conds.setdefault((cpos_ids, cneg_ids), ([], []))
                    slot[1 if eff.negated else 0].append(fid)
        add_t = tuple(dict.fromkeys(adds))
        del_t = tuple(f for f in dict.fromkeys(dels) if f not in add_t)
        cond_t = tuple(
            ConditionalEffect(
                c,
                n,
                tuple(f for f in dict.fromkeys(ca) if f not in add_t),
                tuple(dict.fromkeys(cd)),
            )
            for (c, n), (ca, cd) in conds.items()
        )
        return add_t, del_t, tuple(ce for ce in cond_t if ce.add or ce.delete)

    def axioms(self, axiom_rules: list[AxiomRule]) -> list[GroundAxiom]:
        """One ground axiom per reached binding of each axiom rule (identical ones once)."""
        axioms: list[GroundAxiom] = []
        seen: set[tuple[int, GroundLits]] = set()
        for rule, lits, stratum in axiom_rules:
            pred, hargs = rule.head
            for b in self.joiner.join(rule, rule.body, {}, self.facts):
                self.joiner.poll()
                body = self.ground_lits(lits, b)
                if body is None:
                    continue
                head = self.fact_id(pred, tuple(b.get(a, a) for a in hargs))
                if (head, body) in seen:
                    continue
                seen.add((head, body))
                axioms.append(GroundAxiom(head, body[0], body[1], stratum))
        return axioms

    def goal(self, program: _Program) -> GroundLits:
        """The goal's literals, ``(__goal)`` for a goal axiom, ``(__false)`` when unreachable."""
        if program.simple_goal:
            g = self.ground_lits(program.goal_dnf[0][1], {})
            if g is not None:
                return g
        elif (GOAL_PREDICATE, ()) in self.reached:
            return (self.fact_id(GOAL_PREDICATE, ()),), ()
        return (self.fact_id(FALSE_PREDICATE, ()),), ()

    def task(
        self,
        operators: list[GroundOperator],
        axioms: list[GroundAxiom],
        goal: GroundLits,
        start: float,
    ) -> GroundTask:
        problem, fact_index = self.problem, self.fact_index
        derived_ids = frozenset(
            i
            for i, a in enumerate(self.fact_list)
            if a.predicate in self.derived or a.predicate == GOAL_PREDICATE
        )
        init = frozenset(
            fact_index[a]
            for a in problem.init
            if a in fact_index and fact_index[a] not in derived_ids
        )
        static = frozenset(a for a in problem.init if a.predicate not in self.fluent)
        num_strata = (max((ax.stratum for ax in axioms), default=-1) + 1) if axioms else 0
        return GroundTask(
            name=problem.name,
            facts=self.fact_list,
            fact_index=fact_index,
            init=init,
            goal=goal[0],
            goal_neg=goal[1],
            operators=operators,
            axioms=axioms,
            derived=derived_ids,
            num_strata=num_strata,
            static_facts=static,
            use_costs=problem.metric is not None,
            seconds=time.perf_counter() - start,
        )


def ground(domain: Domain, problem: Problem, *, should_stop: StopCheck | None = None) -> GroundTask:
    """Ground ``problem`` over ``domain`` with relaxed-reachability pruning: normalise into
    rules (step 1), compute the reachable facts (step 2), instantiate (step 3).
    ``should_stop`` (a deadline) is polled in every step's loops:
    ``lazytamp.planner.deadline.Interrupted`` when it returns True."""
    start = time.perf_counter()
    poll = Poll(should_stop, 1024)
    universe = _Universe(type_closure(domain, problem))
    strata = _stratify(domain)
    program = _normalise(domain, problem, _Normaliser(universe, poll), strata)
    poll.now()
    joiner = _Joiner(universe, poll)
    init_atoms = {(a.predicate, a.args) for a in problem.init}
    facts = _reachability(program.rules, init_atoms, joiner)
    poll.now()
    inst = _Instantiator(domain, problem, init_atoms, facts, joiner)
    poll.now()
    operators = inst.operators(program.variants)
    axioms = inst.axioms(program.axiom_rules)
    return inst.task(operators, axioms, inst.goal(program), start)
