"""Lazy stream instantiation: a simplified partial-order planner over streams.

Paper, Section "Lazy Stream Instantiation in Skeleton Search": to expand a node, the
successor function must decide, for each logically applicable action, which stream
instances would produce its stream-certified preconditions from the objects at hand.
The paper casts this as a planning problem in which each stream is an action (its
domain facts are preconditions, its certified facts are effects) and solves it with
a simplified partial-order planner.  ``StreamPlanner.plan`` is that planner:

* goals are stream-certified atoms over objects (initial or optimistic objects of
  the node) and *plan variables* (the action's stream-only parameters, written
  ``?x``);
* a goal over objects only is satisfied by ``problem.init`` or by a fact already
  certified in the node's CG; otherwise an *achiever* is a stream whose certified
  pattern unifies with the goal such that every stream output maps to a fresh plan
  variable (outputs are always new optimistic objects) and every input to an
  available object or to a plan variable produced by another instance of the plan;
  its domain facts become new subgoals (satisfied like any goal);
* one instance may certify several goals (``ik`` certifies ``Conf(?q)`` and
  ``Kin(..., ?q)``): a goal already certified by an instance of the plan is closed;
* the instances are then ordered by their dependencies (CG order); a cyclic or
  incomplete plan (a plan variable nobody produces) is no plan.

Alternative achievers are explored depth-first, so the planner returns every
distinct plan (up to ``max_plans``); with one achiever per predicate, as in the usual
domains, there is no branching at all and a plan costs one pass over the goals.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator, Mapping
from dataclasses import dataclass
from itertools import product

from planner.lifted import is_var
from planner.pddl.model import StreamSchema

GoalAtom = tuple[str, tuple[str, ...]]  # (predicate, args): args are objects or plan variables


@dataclass(frozen=True)
class PlannedInstance:
    """A stream instance of a stream plan: inputs are objects or plan variables; outputs plan variables."""

    stream: StreamSchema
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    certified: tuple[GoalAtom, ...]  # the instance's certified facts, in plan terms


@dataclass(frozen=True)
class StreamPlan:
    instances: tuple[PlannedInstance, ...]  # in CG (topological) order


class _Achiever:
    __slots__ = ("stream", "cert_args", "inputs", "outputs", "domain", "certified", "unbound")

    def __init__(self, stream: StreamSchema, cert_index: int) -> None:
        self.stream = stream
        self.cert_args = stream.certified[cert_index].args
        self.inputs = stream.inputs
        self.outputs = stream.outputs
        self.domain = tuple((a.predicate, a.args) for a in stream.domain)
        self.certified = tuple((a.predicate, a.args) for a in stream.certified)
        in_cert = set(self.cert_args)
        self.unbound = tuple(v for v in stream.inputs if v not in in_cert)


class StreamPlanner:
    """Plans stream instances that certify a set of goal atoms (see the module docstring)."""

    def __init__(self, streams: Collection[StreamSchema], max_plans: int = 16) -> None:
        self.streams = tuple(streams)
        self.max_plans = max_plans
        self.achievers: dict[str, list[_Achiever]] = {}
        for s in self.streams:
            for i, c in enumerate(s.certified):
                self.achievers.setdefault(c.predicate, []).append(_Achiever(s, i))
        self.certified_predicates = frozenset(self.achievers)

    def plan(
        self,
        goals: list[GoalAtom],
        plan_vars: Collection[str],
        facts: Mapping[str, Collection[tuple[str, ...]]],
        universe: Collection[str] = (),
    ) -> list[StreamPlan]:
        """Every distinct stream plan certifying ``goals`` (empty list: the action is not applicable).

        ``plan_vars`` are the variables of ``goals`` that stand for fresh objects (the action's
        stream-only parameters); ``facts`` holds the facts already true (``problem.init`` and
        the facts certified in the node's CG), by predicate.  ``universe`` is used only for
        stream inputs that appear in neither the goal nor a domain fact (rare).
        """
        search = _Search(self, facts, universe, set(plan_vars))
        out: list[StreamPlan] = []
        seen: set[tuple[tuple[str, tuple[str, ...]], ...]] = set()
        # Most specific goals first: a goal with more arguments pins down more of its
        # achiever's inputs (Kin(o, p, ?g, ?q) before Conf(?q)).
        agenda = sorted(dict.fromkeys(goals), key=lambda g: -len(g[1]))
        for instances in search.run(agenda):
            ordered = _cg_order(instances, facts)
            if ordered is None:
                continue
            sig = tuple(sorted((p.stream.name, p.inputs) for p in ordered))
            if sig in seen:
                continue
            seen.add(sig)
            out.append(StreamPlan(tuple(ordered)))
            if len(out) >= self.max_plans:
                break
        return out


class _Search:
    """Depth-first search over achiever choices (one goal at a time, FIFO agenda)."""

    def __init__(
        self,
        planner: StreamPlanner,
        facts: Mapping[str, Collection[tuple[str, ...]]],
        universe: Collection[str],
        plan_vars: set[str],
    ) -> None:
        self.achievers = planner.achievers
        self.facts = facts
        self.universe = universe
        self.plan_vars = plan_vars
        self.fresh = 0

    def run(self, goals: list[GoalAtom]) -> Iterator[list[PlannedInstance]]:
        yield from self._step(goals, 0, [], set(), set(), set())

    def _step(
        self,
        agenda: list[GoalAtom],
        pos: int,
        instances: list[PlannedInstance],
        produced: set[str],
        certified: set[GoalAtom],
        keys: set[tuple[str, tuple[str, ...]]],
    ) -> Iterator[list[PlannedInstance]]:
        facts = self.facts
        while pos < len(agenda):
            goal = agenda[pos]
            if goal in certified:
                pos += 1
                continue
            pred, args = goal
            has_var = False
            for t in args:
                if t[:1] == "?":
                    has_var = True
                    break
            if not has_var:
                rows = facts.get(pred)
                if rows and args in rows:
                    pos += 1
                    continue
            options = list(self._achieve(goal, produced, keys))
            if not options:
                return
            if len(options) == 1:
                inst = options[0]
                instances = instances + [inst]
                produced = produced | set(inst.outputs)
                certified = certified | set(inst.certified)
                keys = keys | {(inst.stream.name, inst.inputs)}
                agenda = agenda + [
                    (p, _sub(a, inst)) for p, a in _domain_of(inst) if (p, _sub(a, inst)) != goal
                ]
                pos += 1
                continue
            for inst in options:
                yield from self._step(
                    agenda
                    + [
                        (p, _sub(a, inst))
                        for p, a in _domain_of(inst)
                        if (p, _sub(a, inst)) != goal
                    ],
                    pos + 1,
                    instances + [inst],
                    produced | set(inst.outputs),
                    certified | set(inst.certified),
                    keys | {(inst.stream.name, inst.inputs)},
                )
            return
        # Every plan variable used must be produced by an instance of the plan.
        for inst in instances:
            for t in inst.inputs:
                if t[:1] == "?" and t not in produced:
                    return
        yield instances

    def _achieve(
        self, goal: GoalAtom, produced: set[str], keys: set[tuple[str, tuple[str, ...]]]
    ) -> Iterator[PlannedInstance]:
        pred, args = goal
        for ach in self.achievers.get(pred, ()):
            sub: dict[str, str] = {}
            ok = True
            for sv, t in zip(ach.cert_args, args, strict=True):
                if is_var(sv):
                    old = sub.get(sv)
                    if old is None:
                        sub[sv] = t
                    elif old != t:
                        ok = False
                        break
                elif sv != t:
                    ok = False
                    break
            if not ok:
                continue
            outs: list[str] = []
            for o in ach.outputs:
                t = sub.get(o)
                if t is None:
                    self.fresh += 1
                    t = f"?#{self.fresh}"
                    sub[o] = t
                elif not (t[:1] == "?" and t in self.plan_vars and t not in produced):
                    ok = False  # an output must be a fresh object
                    break
                if t in outs:
                    ok = False
                    break
                outs.append(t)
            if not ok:
                continue
            for i in ach.inputs:
                t = sub.get(i)
                if t is not None and t in outs:
                    ok = False  # an instance cannot consume its own output
                    break
            if not ok:
                continue
            for s in self._bind_unbound(ach, sub):
                inputs = tuple(s[i] for i in ach.inputs)
                if (ach.stream.name, inputs) in keys:
                    continue
                self.plan_vars.update(outs)
                yield PlannedInstance(
                    ach.stream,
                    inputs,
                    tuple(outs),
                    tuple((p, tuple(s.get(a, a) for a in aa)) for p, aa in ach.certified),
                )

    def _bind_unbound(self, ach: _Achiever, sub: dict[str, str]) -> Iterator[dict[str, str]]:
        """Inputs absent from the unified certified atom are bound by the domain facts at hand."""
        missing = [v for v in ach.unbound if v not in sub]
        if not missing:
            yield sub
            return
        from planner.lifted import conjunction_node, solve

        atoms = [(p, a) for p, a in ach.domain if any(v in missing for v in a)]
        node = conjunction_node([(p, tuple(sub.get(x, x) for x in a)) for p, a in atoms])
        seen: set[tuple[str, ...]] = set()
        for b in solve(node, {}, self.facts, self.universe):
            rest = [v for v in missing if v not in b]
            for vals in product(tuple(self.universe), repeat=len(rest)) if rest else [()]:
                full = dict(sub)
                full.update({v: b[v] for v in missing if v in b})
                full.update(zip(rest, vals, strict=True))
                sig = tuple(full[v] for v in missing)
                if sig not in seen:
                    seen.add(sig)
                    yield full


def _domain_of(inst: PlannedInstance) -> tuple[GoalAtom, ...]:
    return tuple((a.predicate, a.args) for a in inst.stream.domain)


def _sub(args: tuple[str, ...], inst: PlannedInstance) -> tuple[str, ...]:
    s = inst.stream
    m = dict(zip(s.inputs, inst.inputs, strict=True))
    m.update(zip(s.outputs, inst.outputs, strict=True))
    return tuple(m.get(a, a) for a in args)


def _cg_order(
    instances: list[PlannedInstance], facts: Mapping[str, Collection[tuple[str, ...]]]
) -> list[PlannedInstance] | None:
    """Topological (CG) order: producers before consumers, certifiers before the streams whose
    domain facts they certify; ties keep planning order.  None when the plan is cyclic."""
    n = len(instances)
    if n <= 1:
        return list(instances)
    producer = {o: i for i, inst in enumerate(instances) for o in inst.outputs}
    certifier: dict[GoalAtom, int] = {}
    for i, inst in enumerate(instances):
        for c in inst.certified:
            certifier.setdefault(c, i)
    deps: list[set[int]] = [set() for _ in range(n)]
    for i, inst in enumerate(instances):
        for t in inst.inputs:
            j = producer.get(t)
            if j is not None and j != i:
                deps[i].add(j)
        for p, a in _domain_of(inst):
            g = (p, _sub(a, inst))
            rows = facts.get(p)
            if rows and g[1] in rows:
                continue
            j = certifier.get(g)
            if j is not None and j != i:
                deps[i].add(j)
    order: list[PlannedInstance] = []
    done = [False] * n
    remaining = n
    while remaining:
        progressed = False
        for i in range(n):
            if not done[i] and all(done[j] for j in deps[i]):
                done[i] = True
                order.append(instances[i])
                remaining -= 1
                progressed = True
                break
        if not progressed:
            return None
    return order
