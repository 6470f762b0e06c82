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
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from itertools import product
from typing import Any

import numpy as np
from lazytamp.planner.heuristics.relaxed import (
    RelaxedHeuristic,
    RelaxedOperator,
    RelaxedTask,
    make_heuristic,
)
from lazytamp.planner.lazy.feasibility import stream_feasibility
from lazytamp.planner.lazy.lifted import (
    CNode,
    Interrupted,
    compile_condition,
    compile_join,
    conjunction_node,
    positive_disjuncts,
    solve,
    substitute,
)
from lazytamp.planner.pddl.model import TRUE
from lazytamp.planner.structs import PDDLStreamProblem

Fact = tuple[str, tuple[str, ...]]


def _never() -> bool:
    return False


def placeholder(stream: str, inputs: Iterable[str], index: int) -> str:
    """The placeholder of output ``index`` of ``stream(inputs)`` in the relaxed problem.

    Initial objects are kept by name, optimistic inputs (names starting with ``#``) become
    ``*``, so the set of placeholders is finite whatever the nesting of streams.
    """
    return f"#{stream}({','.join('*' if i[:1] == '#' else i for i in inputs)})[{index}]"


class OptimisticHeuristic:
    """A heuristic on the optimistic relaxed problem of one PDDLStream problem."""

    def __init__(
        self,
        problem: PDDLStreamProblem,
        name: str = "hadd",
        should_stop: Callable[[], bool] | None = None,
    ) -> None:
        """``should_stop`` (the run's deadline / cancel flag) is polled in the fixpoint loops;
        when it returns True construction raises ``lazytamp.planner.lazy.lifted.Interrupted``."""
        self.name = name
        stop = should_stop if should_stop is not None else _never
        domain = problem.domain
        fluent = domain.fluent_predicates
        derived = domain.derived_predicates
        self.dynamic = fluent | derived

        reached: dict[str, dict[tuple[str, ...], None]] = {}  # dicts: run-independent order
        objects: dict[str, None] = {}
        for atom in sorted(problem.init, key=str):
            reached.setdefault(atom.predicate, {})[atom.args] = None
            for a in atom.args:
                objects.setdefault(a, None)
        for c in domain.constants:
            objects.setdefault(c, None)
        universe = tuple(objects)  # placeholders are bound by the stream facts, never enumerated
        self.universe = universe

        # 2. Rules: (cost, head-producing adds, precondition conjunction).
        rules: list[tuple[float, CNode, list[tuple[str, tuple[str, ...]]], tuple[str, ...]]] = []
        # per rule: (action name, its parameters) for the rules of actions, None otherwise
        rule_actions: list[tuple[str, tuple[str, ...]] | None] = []
        for act in domain.actions:
            params = tuple(p.name for p in act.parameters)
            pre = compile_condition(act.precondition)
            for disj in positive_disjuncts(pre):
                plain = [
                    (e.atom.predicate, e.atom.args)
                    for e in act.effects
                    if not e.negated and e.condition == _TRUE and not e.parameters
                ]
                if plain:
                    rules.append((1.0, conjunction_node(disj), plain, params))
                    rule_actions.append((act.name, params))
                for e in act.effects:
                    if e.negated or (e.condition == _TRUE and not e.parameters):
                        continue
                    eparams = tuple(p.name for p in e.parameters)
                    for cdisj in positive_disjuncts(compile_condition(e.condition)):
                        rules.append(
                            (
                                1.0,
                                conjunction_node(disj + cdisj),
                                [(e.atom.predicate, e.atom.args)],
                                params + eparams,
                            )
                        )
                        rule_actions.append((act.name, params))
        for ax in domain.axioms:
            head = tuple(p.name for p in ax.parameters)
            for disj in positive_disjuncts(compile_condition(ax.condition)):
                rules.append((0.0, conjunction_node(disj), [(ax.predicate, head)], head))
                rule_actions.append(None)

        # 3. Goal: a zero-cost rule towards the artificial fact ("@goal", ()).
        goal_node = compile_condition(problem.goal)
        for disj in positive_disjuncts(goal_node):
            rules.append((0.0, conjunction_node(disj), [("@goal", ())], ()))
            rule_actions.append(None)

        # Predicates whose (optimistic) facts the relaxed operators need, and the streams
        # that must be closed over to provide them (transitively through stream domains).
        needed: set[str] = set()
        for _, node, _, _ in rules:
            needed.update(p for p, _ in _atoms(node))
        axiom_preds: set[str] = set()
        for ax in domain.axioms:
            for disj in positive_disjuncts(compile_condition(ax.condition)):
                axiom_preds.update(p for p, _ in disj)
        for disj in positive_disjuncts(goal_node):
            axiom_preds.update(p for p, _ in disj)
        streams = list(problem.streams.streams)
        used: list = []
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
        # A stream keeps its initial-object inputs in its placeholders only when its facts
        # feed derived predicates or the goal (e.g. a pose sampled in a region, for On).
        self._coarse: dict[tuple[str, int], str] = {}  # placeholders without inputs
        self.keep_inputs = {
            st.name: any(c.predicate in axiom_preds for c in st.certified) for st in streams
        }

        # 1. Stream closure: optimistic certified facts over objects and placeholders.
        self._stream_closure(used, reached, universe, stop)
        static = {p: frozenset(rows) for p, rows in reached.items() if p not in self.dynamic}

        # 4. Reachability grounding (fixpoint over the reached facts).
        fact_ids: dict[Fact, int] = {}

        def fid(f: Fact) -> int:
            i = fact_ids.get(f)
            if i is None:
                i = fact_ids[f] = len(fact_ids)
            return i

        seen_ops: set[tuple[int, tuple[str | None, ...]]] = set()
        ops: list[RelaxedOperator] = []
        # action name -> [(relaxed operator index, its action arguments)]
        self.action_ops: dict[str, list[tuple[int, tuple[str | None, ...]]]] = {}
        joins = [_join(node, universe, stop) for _, node, _, _ in rules]
        changed = True
        while changed:
            changed = False
            for ri, (cost, node, adds, _vars) in enumerate(rules):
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
                        pre_ids = []
                        for p, a in _atoms(node):
                            if p in self.dynamic:
                                pre_ids.append(fid((p, substitute(a, nb))))
                        add_ids = []
                        for p, a in adds:
                            g = substitute(a, nb)
                            add_ids.append(fid((p, g)))
                            rows = reached.setdefault(p, {})
                            if g not in rows:
                                rows[g] = None
                                changed = True
                        ra = rule_actions[ri]
                        if ra is not None:
                            self.action_ops.setdefault(ra[0], []).append(
                                (len(ops), tuple(nb.get(v) for v in ra[1]))
                            )
                        ops.append(
                            RelaxedOperator(tuple(sorted(set(pre_ids))), tuple(add_ids), cost)
                        )
        goal_id = fid(("@goal", ()))
        self.fact_ids = fact_ids
        self.static = static
        self.task = RelaxedTask(len(fact_ids), ops, (goal_id,))
        self._h = make_heuristic(name, self.task) if ops else None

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
        streams: list,
        reached: dict[str, dict[tuple[str, ...], None]],
        universe: tuple[str, ...],
        stop: Callable[[], bool],
    ) -> None:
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


def _join(
    node: CNode, universe: tuple[str, ...], stop: Callable[[], bool] = _never
) -> Callable[[dict], list[dict]]:
    """``facts -> list(solve(node, {}, facts, universe))``, compiled when possible (the list is
    taken before the caller adds facts; a fresh index cache per call, as facts grow).  ``stop``
    is polled every 1024 rows (a join can be huge): ``Interrupted`` when it returns True."""
    fn = compile_join(node)

    def rows(facts: dict) -> list[dict]:
        it = solve(node, {}, facts, universe) if fn is None else fn(facts, {})
        out: list[dict] = []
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

    def __init__(self, space: Any, table: Any) -> None:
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
        self._cache: dict[Hashable, tuple[int, tuple, float]] = {}
        self._epoch = 0  # bumped whenever Φ may have changed (``refresh``)
        self._entry_costs: dict[int, float] = {}  # entry -> 1/φ, this epoch
        self._arrays: dict[tuple, np.ndarray] = {}  # signature -> operator costs

    def register(self, goal_node: Any) -> int:
        """Add the entries of the skeleton ending at ``goal_node`` (after its refinement
        updated Φ); returns how many were new."""
        space, table = self.space, self.table
        origin, key_of = space.object_origin, space.key_of
        added = 0
        path = []
        n = goal_node
        while n is not None and n.action is not None:
            path.append(n)
            n = n.parent
        for node in path:
            action = node.action
            failing = [i for i in action.streams if stream_feasibility(i.key, table) < 1.0]
            if not failing:
                continue
            producer = {o: inst for inst in action.streams for o in inst.outputs}
            relaxed_args = tuple(origin.get(a, a) for a in action.args)
            state = space.state_key(node.parent)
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
        self.refresh()
        return added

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

    def __call__(self, node: Any) -> float:
        space = self.space
        if not self.entries:
            return space.heuristic(node)
        h = self._value(node)
        space.release_facts(node)
        return h

    def _value(self, node: Any) -> float:
        space = self.space
        key = space.state_key(node)
        hit = self._cache.get(key)
        epoch = self._epoch
        if hit is not None and hit[0] == epoch:
            return hit[2]
        entries = self.entries
        active = list(self._always)
        by_fact = self._by_fact
        facts = None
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
