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

With known-value binding (``StreamPlanner(known=True)``, from ``PDDLStreamProblem.known_values``:
PDDLStream's semantics, Section "Background: PDDL and PDDLStream") a plan variable is not always
a fresh output: ``_KnownSearch`` also binds it to an existing object whose facts at hand match
the goal (an initial object, or an earlier output of the skeleton), and a stream input that the
certified atom leaves open becomes a variable bound the same way by the instance's domain facts,
or produced by another instance of the plan; the plan records the action's variables it bound
(``StreamPlan.bound``).

``StreamPlanner.plan_slots`` (what the skeleton search calls) memoises ``plan`` up to a
renaming of objects: the planner sees objects only through their equalities and through
membership tests on the facts, so its result for goals with the same pattern of objects is
reused whenever the membership tests of the memoised run (its trace) answer the same.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Collection, Iterator, Mapping
from dataclasses import dataclass
from itertools import product
from operator import itemgetter
from typing import cast

from lazytamp.planner.codegen import define, function_src, tuple_src
from lazytamp.planner.lazy.lifted import is_var
from lazytamp.planner.pddl.model import StreamSchema

GoalAtom = tuple[str, tuple[str, ...]]  # (predicate, args): args are objects or plan variables
Binding = dict[str, str]  # plan variable -> object
_Option = tuple[Binding | None, "PlannedInstance | None"]  # known-value search: bind or achieve


class PlannedInstance:
    """A stream instance of a stream plan: inputs are objects or plan variables; outputs plan variables."""

    __slots__ = ("stream", "inputs", "outputs", "certified", "domain")

    def __init__(
        self,
        stream: StreamSchema,
        inputs: tuple[str, ...],
        outputs: tuple[str, ...],
        certified: tuple[GoalAtom, ...],  # the instance's certified facts, in plan terms
        domain: tuple[GoalAtom, ...] = (),  # its domain facts, in plan terms
    ) -> None:
        self.stream = stream
        self.inputs = inputs
        self.outputs = outputs
        self.certified = certified
        self.domain = domain

    def __repr__(self) -> str:
        return f"PlannedInstance({self.stream.name}{self.inputs} -> {self.outputs})"


@dataclass(frozen=True)
class StreamPlan:
    instances: tuple[PlannedInstance, ...]  # in CG (topological) order
    # known-value planning: the plan variables (action parameters) bound to existing objects
    bound: tuple[tuple[str, str], ...] = ()


Template = tuple[int | str, ...]  # per argument: an index into inputs + outputs, or a constant


class _Achiever:
    """A stream as an achiever of one of its certified atoms, precompiled to index templates."""

    __slots__ = (
        "stream",
        "cert_map",
        "n_in",
        "n_out",
        "domain",
        "certified",
        "unbound",
        "domain_templates",
        "inverse",
    )

    def __init__(self, stream: StreamSchema, cert_index: int) -> None:
        self.stream = stream
        variables = {v: i for i, v in enumerate(stream.inputs + stream.outputs)}

        def template(args: tuple[str, ...]) -> Template:
            return tuple(variables.get(a, a) if is_var(a) else a for a in args)

        self.cert_map = template(stream.certified[cert_index].args)
        self.n_in = len(stream.inputs)
        self.n_out = len(stream.outputs)
        self.domain_templates = tuple((a.predicate, template(a.args)) for a in stream.domain)
        self.domain = tuple((p, _filler(t)) for p, t in self.domain_templates)
        self.certified = tuple((a.predicate, _filler(template(a.args))) for a in stream.certified)
        in_cert = {k for k in self.cert_map if isinstance(k, int)}
        self.unbound = tuple(i for i in range(self.n_in) if i not in in_cert)
        # When the certified atom's arguments are distinct variables, unification is a
        # permutation: inverse[i] is the goal position giving variable i (-1: not in the atom).
        ints = [k for k in self.cert_map if isinstance(k, int)]
        self.inverse: tuple[int, ...] | None = None
        if len(ints) == len(self.cert_map) == len(set(ints)):
            pos = {k: j for j, k in enumerate(self.cert_map)}
            self.inverse = tuple(pos.get(i, -1) for i in range(self.n_in + self.n_out))


def _unify(cert_map: Template, args: tuple[str, ...], size: int) -> list[str | None] | None:
    """An achiever's instance vector (inputs, then outputs) with the terms its certified atom
    ``cert_map`` (a position in the vector, or a constant) takes from ``args``; None when a
    constant differs or one position would take two terms."""
    vec: list[str | None] = [None] * size
    for k, t in zip(cert_map, args, strict=True):
        if isinstance(k, int):
            old = vec[k]
            if old is None:
                vec[k] = t
            elif old != t:
                return None
        elif k != t:
            return None
    return vec


def _filler(tpl: Template) -> Callable[[list[str]], tuple[str, ...]]:
    """A fast function vec -> the template's arguments (itemgetter when all are variables)."""
    ints = [x for x in tpl if isinstance(x, int)]
    if len(ints) == len(tpl):
        if len(ints) >= 2:
            return cast(Callable[[list[str]], tuple[str, ...]], itemgetter(*ints))
        if len(ints) == 1:
            i = ints[0]
            return lambda vec: (vec[i],)
        return lambda vec: ()
    return lambda vec: tuple([vec[x] if isinstance(x, int) else x for x in tpl])


class StreamPlanner:
    """Plans stream instances that certify a set of goal atoms (see the module docstring)."""

    def __init__(
        self, streams: Collection[StreamSchema], max_plans: int = 16, known: bool = False
    ) -> None:
        self.streams = tuple(streams)
        # known-value binding (``PDDLStreamProblem.known_values``, ``_KnownSearch``): a plan
        # variable may also be an existing object, and a stream input absent from the goals
        # an existing object or another instance's output
        self.known = known
        self.max_plans = max(max_plans, KNOWN_MAX_PLANS) if known else max_plans
        self.achievers: dict[str, list[_Achiever]] = {}
        for s in self.streams:
            for i, c in enumerate(s.certified):
                self.achievers.setdefault(c.predicate, []).append(_Achiever(s, i))
        self.certified_predicates = frozenset(self.achievers)
        # Objects written in stream declarations: the planner compares goal terms with them.
        consts: set[str] = set()
        for s in self.streams:
            for a in (*s.domain, *s.certified):
                consts.update(t for t in a.args if not is_var(t))
        self.constants = frozenset(consts)
        self.max_variants = 8  # memo entries (distinct traces) kept per goal pattern
        self._memo: dict[tuple[object, ...], list[_MemoEntry]] = {}
        # known-value plans are never memoised (they read the facts' rows): their slot plans are
        # interned by structure instead, so that what callers keep per plan (recipes) is shared
        self._interned: dict[tuple[object, ...], SlotPlan] = {}
        self.memo_hits = 0
        self.memo_misses = 0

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
        return self._plan(goals, plan_vars, facts, universe, None)[0]

    def _plan(
        self,
        goals: list[GoalAtom],
        plan_vars: Collection[str],
        facts: Mapping[str, Collection[tuple[str, ...]]],
        universe: Collection[str],
        trace: list[tuple[str, tuple[str, ...], bool]] | None,
    ) -> tuple[list[StreamPlan], bool]:
        """``plan``, recording every membership test on ``facts`` in ``trace`` (when given).

        The second value is True when the search also enumerated ``facts`` or ``universe``
        (inputs bound by domain facts): its result then depends on more than the trace.
        """
        if self.known:
            return self._plan_known(goals, plan_vars, facts, universe, trace)
        search = _Search(self, facts, universe, set(plan_vars), trace)
        out: list[StreamPlan] = []
        seen: set[tuple[tuple[str, tuple[str, ...]], ...]] = set()
        # Most specific goals first: a goal with more arguments pins down more of its
        # achiever's inputs (Kin(o, p, ?g, ?q) before Conf(?q)).
        agenda = sorted(dict.fromkeys(goals), key=lambda g: -len(g[1]))
        for instances in search.run(agenda):
            ordered = _cg_order(instances, facts, trace)
            if ordered is None:
                continue
            sig = tuple(sorted((p.stream.name, p.inputs) for p in ordered))
            if sig in seen:
                continue
            seen.add(sig)
            out.append(StreamPlan(tuple(ordered)))
            if len(out) >= self.max_plans:
                break
        return out, search.opaque

    def _plan_known(
        self,
        goals: list[GoalAtom],
        plan_vars: Collection[str],
        facts: Mapping[str, Collection[tuple[str, ...]]],
        universe: Collection[str],
        trace: list[tuple[str, tuple[str, ...], bool]] | None,
    ) -> tuple[list[StreamPlan], bool]:
        """``_plan`` with known-value binding (``_KnownSearch``): each plan's instances in CG
        order and the action's plan variables bound to existing objects.  The plan's own
        variables are named by position (``?#<instance>.<output>``), so the same plan found
        again has the same names (and one interned slot plan, ``plan_slots``)."""
        search = _KnownSearch(self, facts, universe, plan_vars, trace)
        out: list[StreamPlan] = []
        seen: set[object] = set()
        agenda = sorted(dict.fromkeys(goals), key=lambda g: -len(g[1]))
        for instances, bound in search.run(agenda):
            ordered = _cg_order(instances, facts, trace)
            if ordered is None:
                continue
            sig = (tuple(sorted((p.stream.name, p.inputs) for p in ordered)), bound)
            if sig in seen:
                continue
            seen.add(sig)
            out.append(StreamPlan(tuple(ordered), bound))
            if len(out) >= self.max_plans:
                break
        return out, search.opaque

    def plan_slots(
        self,
        goals: list[GoalAtom],
        plan_vars: tuple[str, ...],
        facts: Mapping[str, Collection[tuple[str, ...]]],
        universe: Collection[str] = (),
    ) -> tuple[list[str], tuple[SlotPlan, ...]]:
        """``plan`` memoised up to a renaming of objects: returns ``(objects, plans)``.

        The plans are written over *slots*: an int term is ``objects[i]``, a ``?`` term a plan
        variable (see ``SlotPlan``).  The planner looks at the goals' objects only through
        their equalities (and equality with the constants of stream declarations) and through
        membership tests on ``facts``, so the goals are keyed by the action's plan variables and
        their pattern of objects (each object replaced by the index of its first occurrence;
        stream constants kept), and each memo entry keeps the membership tests of the run that
        produced it (the *trace*).  An entry is reused when every test of its trace gives the
        same answer on the current facts; the planner would then take exactly the same steps.
        Calls whose search enumerated facts or the universe are never memoised.
        """
        consts = self.constants
        terms = [t for _, args in goals for t in args]
        # first-occurrence order (every value is set below)
        slot = cast(dict[str, int | str], dict.fromkeys(terms))
        objs: list[str] = []
        for t in slot:
            if t[:1] == "?" or t in consts:
                slot[t] = t  # plan variables and stream constants stand for themselves
            else:
                slot[t] = len(objs)
                objs.append(t)
        k = (
            plan_vars,
            tuple([p for p, _ in goals]),
            tuple([len(a) for _, a in goals]),
            tuple(map(slot.__getitem__, terms)),
        )
        entries = self._memo.get(k)
        if entries is not None and entries is not _OPAQUE:
            for entry in entries:
                vec = objs + entry.extra if entry.extra else objs
                if entry.check(vec, facts):
                    self.memo_hits += 1
                    return vec, entry.plans
        self.memo_misses += 1
        trace: list[tuple[str, tuple[str, ...], bool]] = []
        plans, opaque = self._plan(goals, plan_vars, facts, universe, trace)
        entry, cacheable = _abstract(plans, trace, slot, objs, consts)
        vec = objs + entry.extra if entry.extra else objs
        if opaque:
            self._memo[k] = _OPAQUE
            if self.known:  # the same slot plans recur: one object each, with its recipes
                intern = self._interned.setdefault
                plans_out = tuple(intern(_slot_plan_key(sp), sp) for sp in entry.plans)
                return vec, plans_out
        elif cacheable and entries is not _OPAQUE:
            if entries is None:
                self._memo[k] = [entry]
            elif len(entries) < self.max_variants:
                entries.append(entry)
        return vec, entry.plans


class _Search:
    """Depth-first search over achiever choices (one goal at a time, FIFO agenda)."""

    def __init__(
        self,
        planner: StreamPlanner,
        facts: Mapping[str, Collection[tuple[str, ...]]],
        universe: Collection[str],
        plan_vars: set[str],
        trace: list[tuple[str, tuple[str, ...], bool]] | None = None,
    ) -> None:
        self.achievers = planner.achievers
        self.facts = facts
        self.universe = universe
        self.plan_vars = plan_vars
        self.fresh = 0
        self.trace = trace
        self.opaque = False  # True once facts or the universe were enumerated

    def run(self, goals: list[GoalAtom]) -> Iterator[list[PlannedInstance]]:
        yield from self._step(list(goals), 0, [], set(), set(), set())

    def _step(
        self,
        agenda: list[GoalAtom],
        pos: int,
        instances: list[PlannedInstance],
        produced: set[str],
        certified: set[GoalAtom],
        keys: set[tuple[str, tuple[str, ...]]],
    ) -> Iterator[list[PlannedInstance]]:
        """Close the agenda from ``pos`` on; the containers are owned (mutated) by this call."""
        facts = self.facts
        while pos < len(agenda):
            goal = agenda[pos]
            pos += 1
            if goal in certified:
                continue
            pred, args = goal
            for t in args:
                if t[:1] == "?":
                    break
            else:
                rows = facts.get(pred)
                hit = rows is not None and args in rows
                if self.trace is not None:
                    self.trace.append((pred, args, hit))
                if hit:
                    continue
            options = self._achieve(goal, produced, keys)
            if not options:
                return
            if len(options) > 1:
                for inst in options:
                    a2, i2, p2, c2, k2 = (
                        list(agenda),
                        list(instances),
                        set(produced),
                        set(certified),
                        set(keys),
                    )
                    _add(inst, goal, a2, i2, p2, c2, k2)
                    yield from self._step(a2, pos, i2, p2, c2, k2)
                return
            _add(options[0], goal, agenda, instances, produced, certified, keys)
        # Every plan variable used must be produced by an instance of the plan.
        for inst in instances:
            for t in inst.inputs:
                if t[:1] == "?" and t not in produced:
                    return
        yield instances

    def _achieve(
        self, goal: GoalAtom, produced: set[str], keys: set[tuple[str, tuple[str, ...]]]
    ) -> list[PlannedInstance]:
        pred, args = goal
        out: list[PlannedInstance] = []
        plan_vars = self.plan_vars
        for ach in self.achievers.get(pred, ()):
            n_in = ach.n_in
            ok = True
            inv = ach.inverse
            if inv is not None:  # distinct variables only: unification is a permutation
                vec: list[str | None] = [args[j] if j >= 0 else None for j in inv]
            else:
                unified = _unify(ach.cert_map, args, n_in + ach.n_out)
                if unified is None:
                    continue
                vec = unified
            for j in range(n_in, n_in + ach.n_out):
                o = vec[j]
                if o is None:
                    self.fresh += 1
                    vec[j] = f"?#{self.fresh}"
                elif not (o[:1] == "?" and o in plan_vars and o not in produced):
                    ok = False  # an output must be a fresh object
                    break
            if not ok:
                continue
            if ach.n_out:
                outs = vec[n_in:]
                if len(set(outs)) != len(outs) or any(vec[i] in outs for i in range(n_in)):
                    continue  # two outputs unified, or an instance consuming its own output
            for full in self._bind_unbound(ach, vec):
                inputs = tuple(full[:n_in])
                name = ach.stream.name
                if (name, inputs) in keys:
                    continue
                outputs = tuple(full[n_in:])
                plan_vars.update(outputs)
                out.append(
                    PlannedInstance(
                        ach.stream,
                        inputs,
                        outputs,
                        tuple([(p, f(full)) for p, f in ach.certified]),
                        tuple([(p, f(full)) for p, f in ach.domain]),
                    )
                )
        return out

    def _bind_unbound(self, ach: _Achiever, vec: list[str | None]) -> Iterator[list[str]]:
        """Inputs absent from the unified certified atom are bound by the domain facts at hand
        (every other position of ``vec`` is set)."""
        missing = [i for i in ach.unbound if vec[i] is None]
        if not missing:
            yield cast(list[str], vec)
            return
        self.opaque = True
        from lazytamp.planner.lazy.lifted import conjunction_node, solve

        names = {i: f"?in{i}" for i in missing}
        atoms: list[tuple[str, tuple[str, ...]]] = []
        for p, tpl in ach.domain_templates:
            if any(x in names for x in tpl if x.__class__ is int):
                atoms.append((p, tuple(_fill(x, names, vec) for x in tpl)))
        seen: set[tuple[str, ...]] = set()
        bindings = list(solve(conjunction_node(atoms), {}, self.facts, self.universe))
        if not bindings:
            # a domain fact over a plan variable (one another instance of the plan will produce)
            # is no fact yet: bind the missing inputs by the other domain facts, else over the
            # universe (a PDDLStream :rule from a stream's certified fact, Kin -> Conf), and let
            # that fact be a subgoal
            free = [a for a in atoms if not any(t in self.plan_vars for t in a[1])]
            if len(free) < len(atoms):
                bindings = list(solve(conjunction_node(free), {}, self.facts, self.universe))
        for b in bindings:
            rest = [i for i in missing if names[i] not in b]
            for vals in product(tuple(self.universe), repeat=len(rest)) if rest else [()]:
                full = cast(list[str], list(vec))  # every missing input is set below
                for i in missing:
                    if names[i] in b:
                        full[i] = b[names[i]]
                for i, v in zip(rest, vals, strict=True):
                    full[i] = v
                sig = tuple(full[i] for i in missing)
                if sig not in seen:
                    seen.add(sig)
                    yield full


KNOWN_MAX_PLANS = 256  # plans per call with known-value binding (existing objects multiply them)
KNOWN_MAX_DEPTH = 3  # nesting of instances planned for goals over unbound variables


class _KnownSearch:
    """Stream planning with known-value binding (PDDLStream's semantics of an action parameter
    that only certified facts constrain: any object the facts or some stream could certify).

    Variables (``?x``) are *produced* (an output of an instance of the plan) or *free*.  A goal
    over objects and produced variables only is closed as in ``_Search`` (certified by the plan,
    or a fact at hand) or achieved by a stream.  A goal over free variables is, in turn, matched
    against the facts at hand (each matching row binds its free variables to existing objects:
    initial objects or earlier outputs of the skeleton) or achieved by a stream whose outputs
    take its free variables; a stream input absent from the certified atom becomes a new free
    variable, bound in turn by the instance's domain facts (subgoals).  Goals with the fewest
    free variables go first.  Achievers for goals over free variables nest at most
    ``KNOWN_MAX_DEPTH`` deep; a free variable that no fact constrains ranges over the universe.
    Every search that matched rows is ``opaque`` (its result depends on more than its trace).
    """

    def __init__(
        self,
        planner: StreamPlanner,
        facts: Mapping[str, Collection[tuple[str, ...]]],
        universe: Collection[str],
        plan_vars: Collection[str],
        trace: list[tuple[str, tuple[str, ...], bool]] | None,
    ) -> None:
        self.achievers = planner.achievers
        self.facts = facts
        self.universe = universe
        self.action_vars = tuple(plan_vars)
        self.trace = trace
        self.fresh = 0
        self.opaque = False

    def run(
        self, goals: list[GoalAtom]
    ) -> Iterator[tuple[list[PlannedInstance], tuple[tuple[str, str], ...]]]:
        state = _KState([(g, 0) for g in goals], [], set(), set(), [], {})
        yield from self._step(state)

    def _step(
        self, st: _KState
    ) -> Iterator[tuple[list[PlannedInstance], tuple[tuple[str, str], ...]]]:
        facts = self.facts
        while st.agenda:
            (pred, raw), depth = st.agenda.pop(_next_goal(st.agenda, st.produced, st.bound))
            args = st.resolve(raw)
            if st.is_certified(pred, args):
                continue
            free = [t for t in args if t[:1] == "?" and t not in st.produced]
            if not free:
                if all(t[:1] != "?" for t in args):
                    rows = facts.get(pred)
                    hit = rows is not None and args in rows
                    if self.trace is not None:
                        self.trace.append((pred, args, hit))
                    if hit:
                        continue
                options: list[_Option] = [(None, a) for a in self._achieve(pred, args, st)]
            else:
                options = [(b, None) for b in self._matches(pred, args, set(free))]
                if depth <= KNOWN_MAX_DEPTH:
                    options += [(None, a) for a in self._achieve(pred, args, st)]
            if not options:
                return
            if len(options) == 1:
                _apply(st, options[0], (pred, args), depth)
                continue
            for opt in options:
                nxt = st.copy()
                _apply(nxt, opt, (pred, args), depth)
                yield from self._step(nxt)
            return
        yield from self._close(st)

    def _close(
        self, st: _KState
    ) -> Iterator[tuple[list[PlannedInstance], tuple[tuple[str, str], ...]]]:
        """The plan with its bindings substituted; the free variables no goal constrained bound
        over the universe; a plan with two instances of one stream on the same inputs dropped."""
        produced, bound = st.produced, st.bound
        left: dict[str, None] = {}
        for inst in st.instances:
            for t in inst.inputs:
                if t[:1] == "?" and t not in produced and t not in bound:
                    left[t] = None
        for v in self.action_vars:
            if v not in produced and v not in bound:
                left[v] = None
        if not left:  # the usual case: every variable produced or bound (a leaf's state is its own)
            yield from self._closed(st.instances, bound)
            return
        self.opaque = True
        for vals in product(tuple(self.universe), repeat=len(left)):
            b = dict(bound)
            b.update(zip(left, vals, strict=True))
            yield from self._closed(st.instances, b)

    def _closed(
        self, raw: list[PlannedInstance], bound: Binding
    ) -> Iterator[tuple[list[PlannedInstance], tuple[tuple[str, str], ...]]]:
        instances = _substituted(raw, bound)
        if len(instances) > 1:
            keys = {(inst.stream.name, inst.inputs) for inst in instances}
            if len(keys) < len(instances):
                return
        yield instances, tuple([(v, bound[v]) for v in self.action_vars if v in bound])

    def _matches(self, pred: str, args: tuple[str, ...], free: set[str]) -> Iterator[Binding]:
        """Bindings of the free variables of ``(pred, args)`` by the rows of the facts at hand."""
        self.opaque = True  # the result depends on the rows, even on there being none
        rows = self.facts.get(pred)
        if not rows:
            return
        for row in rows:
            b: dict[str, str] = {}
            for t, o in zip(args, row, strict=True):
                if t in free:
                    old = b.get(t)
                    if old is None:
                        b[t] = o
                    elif old != o:
                        break
                elif t != o:
                    break
            else:
                yield b

    def _achieve(self, pred: str, args: tuple[str, ...], st: _KState) -> list[PlannedInstance]:
        out: list[PlannedInstance] = []
        produced = st.produced
        for ach in self.achievers.get(pred, ()):
            n_in = ach.n_in
            unified = _unify(ach.cert_map, args, n_in + ach.n_out)
            if unified is None:
                continue
            vec = unified
            ok = True
            for j in range(n_in, n_in + ach.n_out):
                o = vec[j]
                if o is None:
                    # named by position in the partial plan: one plan, one set of names
                    vec[j] = f"?#{len(st.instances)}.{j - n_in}"
                elif not (o[:1] == "?" and o not in produced):
                    ok = False  # an output is a fresh object: a free variable takes it
                    break
            if not ok:
                continue
            outs = vec[n_in:]
            if len(set(outs)) != len(outs) or any(vec[i] in outs for i in range(n_in)):
                continue  # two outputs unified, or an instance consuming its own output
            for i in range(n_in):
                if vec[i] is None:  # an input the goal leaves open: bound by its domain facts
                    self.fresh += 1
                    vec[i] = f"?u{self.fresh}"
            full = cast(list[str], vec)
            out.append(
                PlannedInstance(
                    ach.stream,
                    tuple(full[:n_in]),
                    tuple(full[n_in:]),
                    tuple([(p, f(full)) for p, f in ach.certified]),
                    tuple([(p, f(full)) for p, f in ach.domain]),
                )
            )
        return out


class _KState:
    """The partial plan of ``_KnownSearch``: the agenda (goal, nesting depth), the instances,
    the produced variables, the facts the instances certify (those over free variables apart:
    a later binding changes them) and the bindings of free variables to objects.  Bindings are
    substituted when a goal is read (``resolve``) and once more when the plan is complete."""

    __slots__ = ("agenda", "instances", "produced", "certified", "open_certified", "bound")

    def __init__(
        self,
        agenda: list[tuple[GoalAtom, int]],
        instances: list[PlannedInstance],
        produced: set[str],
        certified: set[GoalAtom],
        open_certified: list[GoalAtom],
        bound: Binding,
    ) -> None:
        self.agenda = agenda
        self.instances = instances
        self.produced = produced
        self.certified = certified
        self.open_certified = open_certified
        self.bound = bound

    def copy(self) -> _KState:
        return _KState(
            list(self.agenda),
            list(self.instances),
            set(self.produced),
            set(self.certified),
            list(self.open_certified),
            dict(self.bound),
        )

    def resolve(self, args: tuple[str, ...]) -> tuple[str, ...]:
        bound = self.bound
        if not bound:
            return args
        return tuple([bound.get(t, t) for t in args])

    def is_certified(self, pred: str, args: tuple[str, ...]) -> bool:
        if (pred, args) in self.certified:
            return True
        return any(p == pred and self.resolve(a) == args for p, a in self.open_certified)

    def bind(self, b: Binding) -> None:
        self.bound.update(b)  # values are objects: no binding names a variable

    def add(self, inst: PlannedInstance, goal: GoalAtom, depth: int) -> None:
        self.instances.append(inst)
        produced = self.produced
        produced.update(inst.outputs)
        for c in inst.certified:
            if any(t[:1] == "?" and t not in produced for t in c[1]):
                self.open_certified.append(c)
            else:
                self.certified.add(c)
        for g in inst.domain:
            if g != goal:
                self.agenda.append((g, depth))


def _substituted(instances: list[PlannedInstance], bound: Binding) -> list[PlannedInstance]:
    """The instances with the bound variables replaced by their objects."""
    if not bound:
        return list(instances)

    def sub(args: tuple[str, ...]) -> tuple[str, ...]:
        return tuple([bound.get(t, t) for t in args])

    out = []
    for inst in instances:
        for t in inst.inputs:
            if t in bound:
                break
        else:  # outputs are never bound: an instance without bound inputs is unchanged
            out.append(inst)
            continue
        out.append(
            PlannedInstance(
                inst.stream,
                sub(inst.inputs),
                inst.outputs,
                tuple([(p, sub(a)) for p, a in inst.certified]),
                tuple([(p, sub(a)) for p, a in inst.domain]),
            )
        )
    return out


def _apply(st: _KState, option: _Option, goal: GoalAtom, depth: int) -> None:
    """One option of a goal of ``_KnownSearch``: a binding by matched facts, or an achiever."""
    b, inst = option
    if b is not None:
        st.bind(b)
    else:
        assert inst is not None
        st.add(inst, goal, depth + 1)


def _next_goal(agenda: list[tuple[GoalAtom, int]], produced: set[str], bound: Binding) -> int:
    """The agenda position of the goal with the fewest free variables (first among equals)."""
    best, best_n = 0, -1
    for i, ((_p, args), _d) in enumerate(agenda):
        n = 0
        for t in args:
            if t[:1] == "?" and t not in produced and t not in bound:
                n += 1
        if n == 0:
            return i
        if best_n < 0 or n < best_n:
            best, best_n = i, n
    return best


def _fill(x: int | str, names: dict[int, str], vec: list[str | None]) -> str:
    """A domain-template argument: a constant, a variable for a missing input, or its object."""
    if not isinstance(x, int):
        return x
    return names[x] if x in names else cast(str, vec[x])


def _add(
    inst: PlannedInstance,
    goal: GoalAtom,
    agenda: list[GoalAtom],
    instances: list[PlannedInstance],
    produced: set[str],
    certified: set[GoalAtom],
    keys: set[tuple[str, tuple[str, ...]]],
) -> None:
    instances.append(inst)
    produced.update(inst.outputs)
    certified.update(inst.certified)
    keys.add((inst.stream.name, inst.inputs))
    for g in inst.domain:
        if g != goal and g not in certified:
            agenda.append(g)


def _cg_order(
    instances: list[PlannedInstance],
    facts: Mapping[str, Collection[tuple[str, ...]]],
    trace: list[tuple[str, tuple[str, ...], bool]] | None = None,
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
    indegree = [0] * n
    users: list[list[int]] = [[] for _ in range(n)]
    for i, inst in enumerate(instances):
        deps: set[int] = set()
        for t in inst.inputs:
            j = producer.get(t)
            if j is not None and j != i:
                deps.add(j)
        for g in inst.domain:
            j = certifier.get(g)
            if j is None or j == i:
                continue
            rows = facts.get(g[0])
            hit = rows is not None and g[1] in rows
            if trace is not None:
                trace.append((g[0], g[1], hit))
            if hit:
                continue
            deps.add(j)
        indegree[i] = len(deps)
        for j in deps:
            users[j].append(i)
    ready = [i for i in range(n) if indegree[i] == 0]
    heapq.heapify(ready)
    order: list[PlannedInstance] = []
    while ready:
        i = heapq.heappop(ready)
        order.append(instances[i])
        for u in users[i]:
            indegree[u] -= 1
            if indegree[u] == 0:
                heapq.heappush(ready, u)
    return order if len(order) == n else None


class SlotInstance:
    """A ``PlannedInstance`` over slots: int terms index the objects vector, ``?`` terms are
    plan variables (every output is one)."""

    __slots__ = ("stream", "inputs", "outputs", "certified")

    def __init__(
        self,
        stream: StreamSchema,
        inputs: tuple[int | str, ...],
        outputs: tuple[str, ...],
        certified: tuple[tuple[str, tuple[int | str, ...]], ...],
    ) -> None:
        self.stream = stream
        self.inputs = inputs
        self.outputs = outputs
        self.certified = certified

    def __repr__(self) -> str:
        return f"SlotInstance({self.stream.name}{self.inputs} -> {self.outputs})"


class SlotPlan:
    """A stream plan over slots (see ``StreamPlanner.plan_slots``), in CG order.

    ``recipes`` is free for the caller to keep what it derives from the plan (the skeleton
    search keeps its per-action child recipe there), as memoised plans are shared.
    """

    __slots__ = ("instances", "n_slots", "recipes", "bound")

    def __init__(
        self,
        instances: tuple[SlotInstance, ...],
        n_slots: int,
        bound: tuple[tuple[str, int | str], ...] = (),
    ) -> None:
        self.instances = instances
        self.n_slots = n_slots  # length of the objects vector the int terms index
        self.recipes: dict[object, object] = {}
        # known-value planning: plan variables bound to existing objects (their slots)
        self.bound = bound

    def __repr__(self) -> str:
        return f"SlotPlan({list(self.instances)})"


def _slot_plan_key(plan: SlotPlan) -> tuple[object, ...]:
    """A slot plan's structure: equal keys, interchangeable plans (certified facts follow from
    the stream and its terms)."""
    return (
        plan.n_slots,
        plan.bound,
        tuple([(i.stream.name, i.inputs, i.outputs) for i in plan.instances]),
    )


class _MemoEntry:
    """One memoised planner run: its plans over slots and the membership tests it made.

    ``check(vec, facts)`` tells whether every test gives its recorded answer on ``facts``;
    an entry checked ``_COMPILE_AFTER`` times compiles its tests to straight-line code.
    """

    __slots__ = ("check", "extra", "plans", "trace", "uses")

    def __init__(
        self,
        trace: list[tuple[str, tuple[int | str, ...], bool]],
        extra: list[str],
        plans: tuple[SlotPlan, ...],
    ) -> None:
        by_pred: dict[str, dict[tuple[tuple[int | str, ...], bool], None]] = {}
        for pred, args, hit in trace:
            by_pred.setdefault(pred, {})[(args, hit)] = None  # order is irrelevant: all must hold
        self.trace = tuple((pred, tuple(tests)) for pred, tests in by_pred.items())
        self.extra = extra  # stream constants the plans or the trace mention beyond the goals
        self.plans = plans
        self.uses = 0
        self.check: _CheckFn = self._check

    def _check(self, v: list[str], facts: Mapping[str, Collection[tuple[str, ...]]]) -> bool:
        self.uses += 1
        if self.uses >= _COMPILE_AFTER:
            self.check = _trace_check(self.trace)
        for pred, tests in self.trace:
            rows = facts.get(pred) or ()
            for args, hit in tests:
                if (tuple([v[i] if i.__class__ is int else i for i in args]) in rows) is not hit:
                    return False
        return True


_COMPILE_AFTER = 16  # checks of a memo entry before its tests are compiled


_CheckFn = Callable[[list[str], Mapping[str, Collection[tuple[str, ...]]]], bool]


def _trace_check(
    trace: tuple[tuple[str, tuple[tuple[tuple[int | str, ...], bool], ...]], ...],
) -> _CheckFn:
    """``_MemoEntry._check`` as generated straight-line code (args: slots of ``vec``, or plan
    variables; tests grouped by predicate)."""
    lines: list[str] = []
    for k, (pred, tests) in enumerate(trace):
        lines.append(f"    R{k} = facts.get({pred!r}) or EMPTY")
        conds = []
        for args, hit in tests:
            tup = tuple_src(f"v[{i}]" if i.__class__ is int else repr(i) for i in args)
            conds.append(f"{tup} {'not in' if hit else 'in'} R{k}")
        for j in range(0, len(conds), 8):
            lines.append(f"    if {' or '.join(conds[j : j + 8])}:")
            lines.append("        return False")
    lines.append("    return True")
    src = function_src("def check(v, facts):", lines)
    return cast(_CheckFn, define(src, "check", {"EMPTY": ()}))


# memo marker: this goal pattern's planning enumerates facts (compared by identity, never filled)
_OPAQUE: list[_MemoEntry] = []


def _abstract(
    plans: list[StreamPlan],
    trace: list[tuple[str, tuple[str, ...], bool]],
    slot: dict[str, int | str],
    objs: list[str],
    consts: frozenset[str],
) -> tuple[_MemoEntry, bool]:
    """Rewrite plans and trace over slots; False when a term is neither a goal object nor a
    stream constant (the plan then depends on more than the goals' pattern)."""
    extra: list[str] = []
    index = {t: i for t, i in slot.items() if i.__class__ is int}
    cacheable = True

    def term(t: str) -> int | str:
        nonlocal cacheable
        if t[:1] == "?":
            return t
        i = index.get(t)
        if i is None:
            if t not in consts:
                cacheable = False
            i = index[t] = len(objs) + len(extra)
            extra.append(t)
        return i

    def terms(args: tuple[str, ...]) -> tuple[int | str, ...]:
        return tuple(term(t) for t in args)

    slot_plans = []
    slot_bound = [tuple((v, term(o)) for v, o in plan.bound) for plan in plans]
    for plan in plans:
        insts = tuple(
            SlotInstance(
                p.stream,
                terms(p.inputs),
                p.outputs,
                tuple((q, terms(a)) for q, a in p.certified),
            )
            for p in plan.instances
        )
        slot_plans.append(insts)
    slot_trace = [(pred, terms(args), hit) for pred, args, hit in trace]
    n = len(objs) + len(extra)
    entry = _MemoEntry(
        slot_trace,
        extra,
        tuple(SlotPlan(i, n, b) for i, b in zip(slot_plans, slot_bound, strict=True)),
    )
    return entry, cacheable
