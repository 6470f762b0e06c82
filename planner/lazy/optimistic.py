"""h = h_add (or h_max, h_ff, goal-count) on the optimistic problem.

Paper, Section "Skeleton Search Routines and their Priority Functions": LAZY's A*
priority is g + h with a domain-agnostic heuristic (h_add, Bonet and Geffner) on the
*optimistic* problem, in which every stream may produce a new object.  Construction
(once per problem):

* **Optimistic placeholders.**  A stream instance over any objects (initial or
  placeholders) certifies its facts with each output set to a placeholder object:
  ``#<stream>()[<i>]``, one per stream output, or, for the streams whose facts feed
  derived predicates or the goal, ``#<stream>(<inputs>)[<i>]`` with the initial-object
  inputs kept and placeholder inputs written ``*`` (``#sample-pose(b1,blue)[0]``), so that a
  pose sampled on ``blue`` never supports ``On(b1, red)``.  Both sets are finite; the coarse
  form keeps the relaxed task small where per-input placeholders would multiply (confs
  and trajectories joined with ``AtConf``).  The closure of ``problem.init`` under the
  streams whose facts some operator needs is computed once: stream domains are never
  fluent, so these facts are true in every state and are dropped from the relaxed
  operators' preconditions (they are optimistically true).  Test streams that only
  certify universal preconditions are never grounded.
* **Relaxed operators**, grounded by reachability (a fixpoint over the reached facts,
  never the cross product): one per action binding (cost 1) and conditional effect,
  one zero-cost operator per derived-predicate binding (body -> head); negative
  preconditions and universal preconditions (the collision tests) are ignored.
* A node's state maps to relaxed facts by replacing each optimistic object with the
  placeholder of the stream output that created it (``SkeletonSpace.object_origin``).

The relaxed task is handed to ``lazytamp.planner.heuristics.relaxed.make_heuristic``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from itertools import product
from typing import TYPE_CHECKING, cast

import numpy as np

from lazytamp.planner.heuristics.relaxed import (
    RelaxedHeuristic,
    RelaxedOperator,
    RelaxedTask,
    make_heuristic,
)
from lazytamp.planner.lazy.feasibility import Feasibility, stream_feasibility
from lazytamp.planner.lazy.lifted import (
    Binding,
    CNode,
    FactBase,
    Interrupted,
    compile_condition,
    compile_join,
    conjunction_node,
    positive_disjuncts,
    solve,
    substitute,
)
from lazytamp.planner.pddl.model import (
    TRUE,
    ActionSchema,
    And,
    Atom,
    Condition,
    Domain,
    StreamSchema,
)
from lazytamp.planner.structs import PDDLStreamProblem

if TYPE_CHECKING:  # skeleton imports this module
    from lazytamp.planner.lazy.skeleton import GroundAction, SkeletonNode, SkeletonSpace

Fact = tuple[str, tuple[str, ...]]


def _never() -> bool:
    return False


def placeholder(stream: str, inputs: Iterable[str], index: int) -> str:
    """The placeholder of output ``index`` of ``stream(inputs)`` in the relaxed problem.

    Initial objects are kept by name, optimistic inputs (names starting with ``#``) become
    ``*``, so the set of placeholders is finite whatever the nesting of streams.
    """
    return f"#{stream}({','.join('*' if i[:1] == '#' else i for i in inputs)})[{index}]"


Reached = dict[str, dict[tuple[str, ...], None]]
"""Facts reached so far, by predicate (dicts as ordered sets: a run-independent order)."""


@dataclass(frozen=True)
class _Rule:
    """A relaxed rule: under each binding of the conjunction ``node`` (positive atoms) the facts
    ``adds`` are reached at ``cost``.  ``action`` is (action name, its parameters) for the rules
    of an action (one per precondition disjunct, and per conditional effect), None for the
    zero-cost rules of an axiom and of the goal."""

    cost: float
    node: CNode
    adds: tuple[Fact, ...]
    action: tuple[str, tuple[str, ...]] | None


@dataclass(frozen=True)
class _Grounding:
    """The relaxed task grounded by reachability: fact ids, operators, and per action the
    operators it grounds to with their action arguments."""

    fact_ids: dict[Fact, int]
    ops: list[RelaxedOperator]
    action_ops: dict[str, list[tuple[int, tuple[str | None, ...]]]]
    goal_id: int


class OptimisticHeuristic:
    """A heuristic on the optimistic relaxed problem of one PDDLStream problem."""

    def __init__(
        self,
        problem: PDDLStreamProblem,
        name: str = "hadd",
        should_stop: Callable[[], bool] | None = None,
    ) -> None:
        """``should_stop`` (the run's deadline / cancel flag) is polled in the fixpoint loops;
        when it returns True construction raises ``lazytamp.planner.lazy.lifted.Interrupted``.

        The steps: the initial facts and objects; the relaxed rules of the actions, axioms and
        goal; the streams whose facts those rules need; the optimistic closure of the initial
        facts under those streams; the relaxed operators grounded by reachability."""
        self.name = name
        stop = should_stop if should_stop is not None else _never
        domain = problem.domain
        self.dynamic = domain.fluent_predicates | domain.derived_predicates
        reached, universe = _initial_facts(problem)
        self.universe = universe  # placeholders are bound by the stream facts, never enumerated
        goal_node = compile_condition(problem.goal)
        rules = _relaxed_rules(domain, goal_node)
        streams = list(problem.streams.streams)
        # A stream keeps its initial-object inputs in its placeholders only when its facts
        # feed derived predicates or the goal (e.g. a pose sampled in a region, for On).
        feeds = _axiom_and_goal_predicates(domain, goal_node)
        self._coarse: dict[tuple[str, int], str] = {}  # placeholders without inputs
        self.keep_inputs = {
            st.name: any(c.predicate in feeds for c in st.certified) for st in streams
        }
        self._stream_closure(_needed_streams(rules, streams), reached, universe, stop)
        self.static = {p: frozenset(rows) for p, rows in reached.items() if p not in self.dynamic}
        ground = _ground_rules(rules, reached, universe, self.dynamic, stop)
        # every fact of the relaxed problem's fixpoint, by predicate (for unreachable_goals)
        self.reached = reached
        self.fact_ids = ground.fact_ids
        self.action_ops = ground.action_ops  # action name -> [(operator index, its arguments)]
        self.task = RelaxedTask(len(ground.fact_ids), ground.ops, (ground.goal_id,))
        self._h = make_heuristic(name, self.task) if ground.ops else None

    def placeholder(self, stream: str, inputs: Iterable[str], index: int) -> str:
        """The placeholder of output ``index`` of ``stream(inputs)`` in this relaxed problem."""
        if self.keep_inputs.get(stream, False):
            return placeholder(stream, inputs, index)
        key = (stream, index)
        p = self._coarse.get(key)
        if p is None:
            p = self._coarse[key] = placeholder(stream, (), index)
        return p

    def _stream_closure(
        self,
        streams: list[StreamSchema],
        reached: Reached,
        universe: tuple[str, ...],
        stop: Callable[[], bool],
    ) -> None:
        """Add to ``reached`` the certified facts of every stream instance over the reached
        facts, each output a placeholder, up to the fixpoint (optimistic stream closure)."""
        compiled = [
            (
                s,
                _join(conjunction_node([(a.predicate, a.args) for a in s.domain]), universe, stop),
            )
            for s in streams
        ]
        changed = True
        while changed:
            changed = False
            for s, join in compiled:
                for b in join(reached):
                    if stop():
                        raise Interrupted("building the optimistic stream closure")
                    free = [v for v in s.inputs if v not in b]
                    for vals in product(universe, repeat=len(free)) if free else [()]:
                        nb = dict(b)
                        nb.update(zip(free, vals, strict=True))
                        ins = [nb[v] for v in s.inputs]
                        for i, o in enumerate(s.outputs):
                            nb[o] = self.placeholder(s.name, ins, i)
                        for c in s.certified:
                            g = substitute(c.args, nb)
                            rows = reached.setdefault(c.predicate, {})
                            if g not in rows:
                                rows[g] = None
                                changed = True

    def evaluate_ids(self, ids: list[int]) -> float:
        """h of a state given as the ids (``fact_ids``) of its relaxed facts."""
        if self._h is None:
            return math.inf
        return self._h(ids)

    @property
    def supports_costs(self) -> bool:
        """Whether ``evaluate_ids_costed`` is available (h_add, h_max, h_ff; not goal-count)."""
        return isinstance(self._h, RelaxedHeuristic)

    def base_costs(self) -> np.ndarray:
        """A fresh copy of the relaxed operators' costs (1 per action, 0 per axiom)."""
        return self._costed().base_costs()

    def matching_ops(self, action: str, pattern: tuple[str | None, ...]) -> list[int]:
        """The relaxed operators of ``action`` whose arguments equal ``pattern`` where it is not
        None (a None position matches any argument)."""
        out = []
        for op, args in self.action_ops.get(action, ()):
            if len(args) == len(pattern) and all(
                p is None or p == a for p, a in zip(pattern, args, strict=True)
            ):
                out.append(op)
        return out

    def evaluate_ids_costed(self, ids: list[int], costs: np.ndarray) -> float:
        """h of a state (ids of its relaxed facts) with the operators' costs ``costs``."""
        return self._costed().with_costs(ids, costs)

    def _costed(self) -> RelaxedHeuristic:
        if not isinstance(self._h, RelaxedHeuristic):
            raise ValueError(f"heuristic {self.name!r} takes no operator costs")
        return self._h

    def evaluate(self, facts: Iterable[Fact]) -> float:
        """h of a state given as fluent facts over initial objects and placeholders."""
        ids = self.fact_ids
        state = []
        for f in facts:
            i = ids.get(f)
            if i is not None:
                state.append(i)
        if self._h is None:
            return math.inf
        return self._h(state)


_TRUE = TRUE  # the model's trivial condition (an empty And)


def unreachable_goals(optimistic: OptimisticHeuristic, goal: Condition) -> list[Atom]:
    """The ground atoms of the goal's conjunction that the optimistic relaxed problem never
    reaches (no action, axiom or stream plan achieves them even with delete effects, negative
    and universal preconditions ignored); an empty list when every one is reached (or the goal
    is not a conjunction of ground atoms)."""
    parts = goal.parts if isinstance(goal, And) else (goal,)
    out = []
    for part in parts:
        if (
            isinstance(part, Atom)
            and part.predicate != "="
            and all(a[:1] != "?" for a in part.args)
        ):
            if part.args not in optimistic.reached.get(part.predicate, {}):
                out.append(part)
    return out


def _initial_facts(problem: PDDLStreamProblem) -> tuple[Reached, tuple[str, ...]]:
    """The initial facts by predicate, and the objects: those of the initial facts, then the
    domain's constants."""
    reached: Reached = {}
    objects: dict[str, None] = {}
    for atom in sorted(problem.init, key=str):
        reached.setdefault(atom.predicate, {})[atom.args] = None
        for a in atom.args:
            objects.setdefault(a, None)
    for c in problem.domain.constants:
        objects.setdefault(c, None)
    return reached, tuple(objects)


def _relaxed_rules(domain: Domain, goal_node: CNode) -> list[_Rule]:
    """The delete relaxation's rules: per action and disjunct of its precondition one rule of
    cost 1 for its unconditional effects and one per conditional effect (and disjunct of its
    condition); per axiom disjunct a zero-cost rule body -> head; per goal disjunct a zero-cost
    rule towards the artificial fact ("@goal", ())."""
    rules: list[_Rule] = []
    for act in domain.actions:
        rules.extend(_action_rules(act))
    for ax in domain.axioms:
        head = tuple(p.name for p in ax.parameters)
        for disj in positive_disjuncts(compile_condition(ax.condition)):
            rules.append(_Rule(0.0, conjunction_node(disj), ((ax.predicate, head),), None))
    for disj in positive_disjuncts(goal_node):
        rules.append(_Rule(0.0, conjunction_node(disj), (("@goal", ()),), None))
    return rules


def _action_rules(act: ActionSchema) -> list[_Rule]:
    """The cost-1 rules of one action (``_relaxed_rules``)."""
    params = tuple(p.name for p in act.parameters)
    action = (act.name, params)
    rules: list[_Rule] = []
    pre = compile_condition(act.precondition)
    for disj in positive_disjuncts(pre):
        plain = tuple(
            (e.atom.predicate, e.atom.args)
            for e in act.effects
            if not e.negated and e.condition == _TRUE and not e.parameters
        )
        if plain:
            rules.append(_Rule(1.0, conjunction_node(disj), plain, action))
        for e in act.effects:
            if e.negated or (e.condition == _TRUE and not e.parameters):
                continue
            for cdisj in positive_disjuncts(compile_condition(e.condition)):
                adds = ((e.atom.predicate, e.atom.args),)
                rules.append(_Rule(1.0, conjunction_node(disj + cdisj), adds, action))
    return rules


def _axiom_and_goal_predicates(domain: Domain, goal_node: CNode) -> set[str]:
    """The predicates in the axioms' bodies and in the goal."""
    preds: set[str] = set()
    for ax in domain.axioms:
        for disj in positive_disjuncts(compile_condition(ax.condition)):
            preds.update(p for p, _ in disj)
    for disj in positive_disjuncts(goal_node):
        preds.update(p for p, _ in disj)
    return preds


def _needed_streams(rules: list[_Rule], streams: list[StreamSchema]) -> list[StreamSchema]:
    """The streams that certify a predicate some rule needs, closed transitively through the
    stream domains, in declaration order."""
    needed: set[str] = set()
    for rule in rules:
        needed.update(p for p, _ in _atoms(rule.node))
    used: list[StreamSchema] = []
    changed = True
    while changed:
        changed = False
        for st in streams:
            if st in used or not any(c.predicate in needed for c in st.certified):
                continue
            used.append(st)
            needed.update(a.predicate for a in st.domain)
            changed = True
    used.sort(key=streams.index)
    return used


def _ground_rules(
    rules: list[_Rule],
    reached: Reached,
    universe: tuple[str, ...],
    dynamic: frozenset[str] | set[str],
    stop: Callable[[], bool],
) -> _Grounding:
    """Reachability grounding: every binding of each rule over the reached facts (variables of
    the adds that the precondition leaves free range over ``universe``) is one relaxed operator
    (preconditions: its fluent and derived facts), and its adds join ``reached``, up to the
    fixpoint."""
    fact_ids: dict[Fact, int] = {}

    def fid(f: Fact) -> int:
        i = fact_ids.get(f)
        if i is None:
            i = fact_ids[f] = len(fact_ids)
        return i

    seen_ops: set[tuple[int, tuple[str | None, ...]]] = set()
    ops: list[RelaxedOperator] = []
    action_ops: dict[str, list[tuple[int, tuple[str | None, ...]]]] = {}
    joins = [_join(rule.node, universe, stop) for rule in rules]
    changed = True
    while changed:
        changed = False
        for ri, rule in enumerate(rules):
            adds = rule.adds
            for b in joins[ri](reached):
                if stop():
                    raise Interrupted("building the optimistic relaxed task")
                free = sorted({t for _, a in adds for t in a if t[:1] == "?" and t not in b})
                for vals in product(universe, repeat=len(free)) if free else [()]:
                    nb = dict(b)
                    nb.update(zip(free, vals, strict=True))
                    sig = (ri, tuple(nb.get(v) for v in sorted(nb)))
                    if sig in seen_ops:
                        continue
                    seen_ops.add(sig)
                    pre_ids = [
                        fid((p, substitute(a, nb))) for p, a in _atoms(rule.node) if p in dynamic
                    ]
                    add_ids = []
                    for p, a in adds:
                        g = substitute(a, nb)
                        add_ids.append(fid((p, g)))
                        rows = reached.setdefault(p, {})
                        if g not in rows:
                            rows[g] = None
                            changed = True
                    if rule.action is not None:
                        name, params = rule.action
                        action_ops.setdefault(name, []).append(
                            (len(ops), tuple(nb.get(v) for v in params))
                        )
                    ops.append(
                        RelaxedOperator(tuple(sorted(set(pre_ids))), tuple(add_ids), rule.cost)
                    )
    goal_id = fid(("@goal", ()))
    return _Grounding(fact_ids, ops, action_ops, goal_id)


def _join(
    node: CNode, universe: tuple[str, ...], stop: Callable[[], bool] = _never
) -> Callable[[FactBase], list[Binding]]:
    """``facts -> list(solve(node, {}, facts, universe))``, compiled when possible (the list is
    taken before the caller adds facts; a fresh index cache per call, as facts grow).  ``stop``
    is polled every 1024 rows (a join can be huge): ``Interrupted`` when it returns True."""
    fn = compile_join(node)

    def rows(facts: FactBase) -> list[Binding]:
        it = solve(node, {}, facts, universe) if fn is None else fn(facts, {})
        out: list[Binding] = []
        append = out.append
        for b in it:
            append(b)
            if not len(out) & 1023 and stop():
                raise Interrupted("joining the relaxed task's preconditions")
        return out

    return rows


def _atoms(node: CNode) -> list[tuple[str, tuple[str, ...]]]:
    if node[0] == "atom":
        return [(node[1], node[2])]
    if node[0] == "and":
        return [(p[1], p[2]) for p in node[1] if p[0] == "atom"]
    return []


# ---------------------------------------------------------------------------
# Feedback costs in the relaxed problem


def _key_facts(space: SkeletonSpace, node: SkeletonNode) -> tuple[Fact, ...]:
    """The node's state key: ``SkeletonSpace.state_key`` is the sorted tuple of its fluent facts
    over CG keys (typed ``Hashable`` for the search routines)."""
    return cast("tuple[Fact, ...]", space.state_key(node))


_Signature = tuple[tuple[int, float], ...]
"""The entries that apply to a state, each with its cost 1/φ, in entry order."""


@dataclass(frozen=True)
class _CostEntry:
    """One stream instance that failed in refinement, seen from the relaxed problem: while the
    facts ``requires`` (over CG keys) hold in a state, the relaxed operators ``ops`` (those of
    the failing action, arguments matched where the instance depends on them) cost at least
    1/φ of the instance's CG key ``key``."""

    key: str
    ops: tuple[int, ...]
    requires: frozenset[Fact]


class FeedbackCostHeuristic:
    """h on the optimistic problem with the feedback costs c(a|s) = 1/φ(a|s) in the relaxed
    operators as well as in g (an option of LAZY's A* priority, ``LazyConfig.heuristic_costs``).

    The paper (Section "Feedback in A* Priority") puts c(a|s) = 1/φ(a|s) in the cost-to-come g
    only, so h (h_add with unit costs on the optimistic problem) never sees a failure: every
    state in which the obstruction that made refinement fail is still there, and every state in
    which it was cleared, get the same h, and A* has to exhaust all the skeletons of lower g
    before it tries one that moves the obstruction.  Here h_add is computed with the action
    costs of the cost model A* optimises: after a refinement, each stream instance of the
    skeleton with φ < 1 becomes an entry; in a state where the facts the instance depended on
    still hold (for a collision test: the moved object at its pose, the obstacle at its pose),
    the relaxed operators of that action cost max(1, 1/φ(key)), φ read from Φ at evaluation.
    Once the obstacle has moved the entry no longer applies, so the state's h drops: the
    heuristic points the search at the obstruction.  Without feedback entries this is exactly
    h on the unit-cost relaxed problem (``SkeletonSpace.heuristic``).

    An entry's relaxed operators: the failing action's arguments mapped to their placeholders,
    compared only at the parameters the instance depends on (its inputs and outputs, closed over
    the action's streams that produce them); its required facts: the fluent facts of the state
    the action was applied in whose arguments (as CG keys) are all among those the instance
    depends on.  Values are memoised per state key; after Φ changed (``refresh``, which
    ``register`` calls) a state's value is recomputed only if the set of entries that apply to
    it, or one of their φ, changed.
    """

    def __init__(self, space: SkeletonSpace, table: Feasibility) -> None:
        opt = space.optimistic
        if opt is None or not opt.supports_costs:
            raise ValueError(
                "feedback costs in h need h_add, h_max or h_ff on the optimistic problem"
            )
        self.space = space
        self.table = table
        self.optimistic = opt
        self._base = opt.base_costs()
        self.entries: list[_CostEntry] = []
        self._seen: set[tuple[str, tuple[int, ...], frozenset[Fact]]] = set()
        self._by_fact: dict[Fact, list[int]] = {}  # one required fact -> entries (index)
        self._always: list[int] = []  # entries without required facts
        # state key -> (epoch, signature of the entries that applied with their costs, h)
        self._cache: dict[tuple[Fact, ...], tuple[int, _Signature, float]] = {}
        self._epoch = 0  # bumped whenever Φ may have changed (``refresh``)
        self._entry_costs: dict[int, float] = {}  # entry -> 1/φ, this epoch
        self._arrays: dict[_Signature, np.ndarray] = {}  # signature -> operator costs
        # a warm start's prior failures not yet met by the search (``_learn_prior``)
        self._prior_pending: set[str] = set(table.prior_failures())

    def register(self, goal_node: SkeletonNode) -> int:
        """Add the entries of the skeleton ending at ``goal_node`` (after its refinement
        updated Φ); returns how many were new."""
        added = 0
        n = goal_node
        while n.action is not None and n.parent is not None:  # up to the root
            added += self._register_step(n.action, n.parent)
            n = n.parent
        self.refresh()
        return added

    def _register_step(self, action: GroundAction, parent: SkeletonNode) -> int:
        """Add an entry for each stream instance of ``action`` (applied in ``parent``'s state)
        with φ < 1; returns how many were new."""
        table = self.table
        failing = [i for i in action.streams if stream_feasibility(i.key, table) < 1.0]
        if not failing:
            return 0
        space = self.space
        origin, key_of = space.object_origin, space.key_of
        added = 0
        producer = {o: inst for inst in action.streams for o in inst.outputs}
        relaxed_args = tuple(origin.get(a, a) for a in action.args)
        state = _key_facts(space, parent)
        for inst in failing:
            deps = set(inst.inputs) | set(inst.outputs)
            todo = list(inst.inputs)
            while todo:
                src = producer.get(todo.pop())
                if src is not None:
                    for o in src.inputs:
                        if o not in deps:
                            deps.add(o)
                            todo.append(o)
            pattern = tuple(
                r if a in deps else None for a, r in zip(action.args, relaxed_args, strict=True)
            )
            ops = tuple(self.optimistic.matching_ops(action.name, pattern))
            if not ops:
                continue
            dep_keys = {key_of(o) for o in deps}
            requires = frozenset(f for f in state if f[1] and all(x in dep_keys for x in f[1]))
            sig = (inst.key, ops, requires)
            if sig in self._seen:
                continue
            self._seen.add(sig)
            idx = len(self.entries)
            self.entries.append(_CostEntry(inst.key, ops, requires))
            if requires:
                self._by_fact.setdefault(min(requires), []).append(idx)
            else:
                self._always.append(idx)
            added += 1
        return added

    def _learn_prior(self, node: SkeletonNode) -> None:
        """A warm start: the first time the search generates an action whose stream instances
        the prior saw fail, those instances become entries, with the facts of the state the
        action is applied in as their conditions (what ``register`` does after a refinement of
        this run).  Later states in which the conditions still hold price the action at its
        prior cost in h as well as in g, so h sees the prior instead of only g."""
        action, parent = node.action, node.parent
        if action is None or parent is None:
            return
        pending = self._prior_pending
        hit = [i.key for i in action.streams if i.key in pending]
        if hit and self._register_step(action, parent):
            self.refresh()
        # an entry's conditions come from the first state met: a key is learned once
        pending.difference_update(hit)

    def refresh(self) -> None:
        """Φ changed (a refinement ran): re-read φ of the entries at the next evaluations
        (``register`` calls it; call it after changing Φ by other means)."""
        self._epoch += 1
        self._entry_costs.clear()
        if len(self._arrays) > 1024:
            self._arrays.clear()

    def _entry_cost(self, i: int) -> float:
        """1/φ of entry ``i``'s key, read from Φ once per epoch."""
        c = self._entry_costs.get(i)
        if c is None:
            c = self._entry_costs[i] = 1.0 / stream_feasibility(self.entries[i].key, self.table)
        return c

    def __call__(self, node: SkeletonNode) -> float:
        space = self.space
        if self._prior_pending:
            self._learn_prior(node)
        if not self.entries:
            return space.heuristic(node)
        h = self._value(node)
        space.release_facts(node)
        return h

    def _value(self, node: SkeletonNode) -> float:
        space = self.space
        key = _key_facts(space, node)
        hit = self._cache.get(key)
        epoch = self._epoch
        if hit is not None and hit[0] == epoch:
            return hit[2]
        entries = self.entries
        active = list(self._always)
        by_fact = self._by_fact
        facts: set[Fact] | None = None
        for f in key:
            cand = by_fact.get(f)
            if cand is not None:
                if facts is None:
                    facts = set(key)
                active.extend(i for i in cand if entries[i].requires <= facts)
        if not active:
            return space.heuristic(node)
        active.sort()
        cost = self._entry_cost
        sig = tuple([(i, cost(i)) for i in active])
        if hit is not None and hit[1] == sig:
            h = hit[2]  # the same entries at the same φ: the value stands
        else:
            costs = self._arrays.get(sig)
            if costs is None:
                costs = self._base.copy()
                for i, c in sig:
                    for op in entries[i].ops:
                        if c > costs[op]:
                            costs[op] = c
                self._arrays[sig] = costs
            h = self.optimistic.evaluate_ids_costed(space.relaxed_ids(node), costs)
        self._cache[key] = (epoch, sig, h)
        return h
