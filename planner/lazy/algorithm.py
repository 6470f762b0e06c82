"""Algorithm 1 of the paper ("Lazy Bi-Level Search"): search -> refine -> feedback.

The paper's pseudocode, and the functions of this module that carry out each line::

    def LAZY(n0, G, search, f)                 # lazy(), lazy_on_space()
      Φ = ∅                                    # set_up (or the caller's Φ: warm start)
      while not timed out                      # Run.should_stop (deadline / cancel)
        π := search(n0, G, f)                  # Run.search_skeleton
        if π = null: break                     #   ... "no_skeleton"
        x := refine(π, N_max, Φ)               # Run.refine (refine_detailed)
        if x ≠ null: return π(x)               # Run.solved (bind_plan)
        use Φ to update f                      # Run.feedback

(Run.failed notes where a refinement failed; ``LazyConfig.max_skeletons`` bounds the loop.  A
sampler that raises or returns no output tuple of its stream's arity is a user's bug, not a
refutation: past ``LazyConfig.max_sampler_errors`` of them (default: the first) the run ends
with status "sampler_error", its message naming the stream and the error; Run.sampler_failed.)

``set_up`` builds what the loop reads (a ``Run``): Φ, the sampler pool, the LevinTS policy, the
priority f (``LAZY_PRIORITIES``), A*'s heuristic with feedback costs, the search routine, the
deadline check and the relay of node expansions to events.

One ``SkeletonSpace`` (the search tree) lives for the whole run: its children are memoised, so
each iteration reruns the search routine (best-first or Beam_W, ``lazytamp.planner.search``)
from the root over the cached tree and only the priorities (``lazytamp.planner.lazy.priority``),
recomputed from the updated Φ, differ.  With LevinTS the space is built without h (its
priority d0/π̄ reads none, so the optimistic relaxed problem is not built; ``space_heuristic``).
Refinement is ``lazytamp.planner.lazy.refine``; Φ is ``lazytamp.planner.lazy.feasibility``.
Each run keeps a few successful stream outputs in Φ, and a warm start whose Φ carries a prior's
replays the prior plans' outputs before sampling (``LazyConfig.replay``, ``SampleReplay`` of
``lazytamp.planner.lazy.replay``; the stats count them as ``samples_replayed``).

Beam_W is the appendix listing with its beam filled by open nodes only
(``lazytamp.planner.search.beam``): a pass that ends without a goal (every child of the beam a
dead end or a state already expanded) is π = null, which ends the run ("no_skeleton") although
the tree may hold other skeletons.

The experiments' ablation "policy-only" (Section "Results and Discussion": the policy "used
greedily to find a single plan skeleton which it tries to refine for the remainder of the
time") is ``search="policy_only"`` (``PolicyOnlySearch``): the first search is one Beam_1 pass
under LevinTS, i.e. from the root the child of largest π̄(a|s) at each step, no backtracking;
every later search returns that same skeleton, so the loop refines it again and again (new
samples each pass, Φ updated) until it is solved or time runs out.  "search-only" needs no
code of its own: LevinTS with the uniform policy (``lazytamp.planner.configs``).

Deadline and cancel flag: the time limit runs from ``started`` (default: the call; a caller
that builds the problem first passes the moment it began) and covers building the search
space.  ``should_stop`` is polled between search steps and refinement evaluations, inside
the construction of the optimistic relaxed task and within each node expansion (once per
action binding: ``lazytamp.planner.deadline.Interrupted``), and a long sampler can poll it
through ``lazytamp.planner.samplers.stop_requested()``; so a run ends within a fraction of a
second of its deadline unless one sampler call ignores it.

Garbage collector: a large search tree holds millions of GC-tracked objects (nodes, actions,
stream instances, fact sets), and each full collection of CPython's cyclic collector walks all
of them (over 1 s with 80,000 generated nodes, about a quarter of the run).  So the run calls
``gc.freeze()`` every few thousand deadline polls (``GCFreezer``): what exists then is left out
of later collections, which only see what is newer; ``gc.unfreeze()`` when the run ends (also
on an exception) hands everything back.  Process-wide, so a caller that froze objects itself
before the run finds them unfrozen afterwards.

The dataclasses of ``lazytamp.planner.structs`` and the signatures of ``lazy`` and
``lazy_on_space`` are the interface the server, the domains and the command line build
against; fields may be added, not removed or renamed.
"""

from __future__ import annotations

import gc
import math
import random
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from lazytamp.planner.deadline import Interrupted
from lazytamp.planner.events import (
    Emitter,
    EventCallback,
    NodeExpanded,
    RefinementFailed,
    RefinementStarted,
    SkeletonFound,
    Solved,
)
from lazytamp.planner.lazy.cg import is_optimistic
from lazytamp.planner.lazy.costs import ActionCosts
from lazytamp.planner.lazy.feasibility import (
    PRIOR_STRENGTH,
    PRIOR_STRENGTH_SEEN,
    Feasibility,
    InMemoryFeasibility,
)
from lazytamp.planner.lazy.fluents import FluentStreams
from lazytamp.planner.lazy.optimistic import (
    FeedbackCostHeuristic,
    OptimisticHeuristic,
    unreachable_goals,
)
from lazytamp.planner.lazy.priority import LazyAStarPriority, LazyPriority, make_lazy_priority
from lazytamp.planner.lazy.refine import (
    PartialGroundings,
    RefinementResult,
    SamplerErrors,
    refine_detailed,
)
from lazytamp.planner.lazy.replay import SampleReplay
from lazytamp.planner.lazy.skeleton import GOAL_ACTION, SkeletonSpace
from lazytamp.planner.pddl.model import And, Atom, Condition, Exists, Forall, Imply, Not, Or
from lazytamp.planner.policy import Policy, get_policy
from lazytamp.planner.samplers import RULE_SAMPLER, SamplerPool, StreamMap
from lazytamp.planner.search import (
    SearchResult,
    beam_search,
    best_first_search,
    widening_beam_search,
)
from lazytamp.planner.structs import (
    BoundAction,
    LazyConfig,
    LazyResult,
    LazyStats,
    LazyStatus,
    PDDLStreamProblem,
)


class ExpansionRelay:
    """The ``on_expand`` hook handed to the search space; forwards to a callback set later."""

    __slots__ = ("callback",)

    def __init__(self) -> None:
        self.callback: Callable[[Any, list[Any]], None] | None = None

    def __call__(self, node: Any, children: list[Any]) -> None:
        if self.callback is not None:
            self.callback(node, children)


class GCFreezer:
    """``gc.freeze()`` every ``every`` ticks while a run lasts, ``gc.unfreeze()`` at its end
    (module docstring); does nothing while the collector is disabled."""

    __slots__ = ("every", "count", "frozen")

    def __init__(self, every: int = 4096) -> None:
        self.every = every
        self.count = 0
        self.frozen = False

    def tick(self) -> None:
        self.count += 1
        if self.count >= self.every:
            self.count = 0
            if gc.isenabled():
                gc.freeze()
                self.frozen = True

    def release(self) -> None:
        if self.frozen:
            gc.unfreeze()
            self.frozen = False


def _finite(value: float) -> float | None:
    """A JSON-safe priority: None where it is not finite (LevinTS's root has log f = log 0)."""
    v = float(value)
    return v if math.isfinite(v) else None


def check_stream_map(problem: PDDLStreamProblem) -> None:
    """Every declared stream has a sampler (rules need none) and the stream file has no
    optimizer (a ValueError naming them, the optimizers with their file:line:col, otherwise)."""
    streams = problem.streams.streams
    optimizers = problem.streams.optimizers
    if optimizers:
        where = ", ".join(f"{o.name!r}" + (f" at {o.loc}" if o.loc else "") for o in optimizers)
        raise ValueError(
            f"optimizers (:optimizer) are not supported yet by LAZY: optimizer(s) {where} of "
            f"{problem.name!r}"
        )
    missing = [s.name for s in streams if not s.rule and s.name not in problem.stream_map]
    if missing:
        raise ValueError(
            f"stream map of {problem.name!r} has no sampler for stream(s): {', '.join(missing)}"
        )
    declared = {s.name for s in streams}
    unknown = sorted(problem.deferred - declared)
    if unknown:
        raise ValueError(
            f"deferred stream(s) of {problem.name!r} not declared in its stream file: "
            f"{', '.join(unknown)}"
        )


def run_stream_map(problem: PDDLStreamProblem) -> StreamMap:
    """The problem's stream map with the always-true test of each ``:rule`` (its certified
    facts hold wherever its domain does)."""
    rules = [s.name for s in problem.streams.streams if s.rule]
    if not rules:
        return problem.stream_map
    out = dict(problem.stream_map)
    for name in rules:
        out.setdefault(name, RULE_SAMPLER)
    return out


def declared_arities(problem: PDDLStreamProblem) -> dict[str, set[int]]:
    """Each predicate the problem may state, with its arities: the domain's :predicates and
    derived predicates, and those the stream file uses (:domain, :certified, :predicate)."""
    out: dict[str, set[int]] = {}
    for name, decl in problem.domain.predicates.items():
        out.setdefault(name, set()).add(decl.arity)
    for ax in problem.domain.axioms:
        out.setdefault(ax.predicate, set()).add(len(ax.parameters))
    sf = problem.streams
    for atom in (
        *(a for s in sf.streams for a in (*s.domain, *s.certified)),
        *(p.head for p in sf.predicates),
        *(a for p in sf.predicates for a in p.domain),
        *(a for f in sf.functions for a in f.domain),
    ):
        out.setdefault(atom.predicate, set()).add(len(atom.args))
    return out


def _condition_atoms(cond: Condition) -> Iterator[Atom]:
    if isinstance(cond, Atom):
        yield cond
    elif isinstance(cond, (And, Or)):
        for part in cond.parts:
            yield from _condition_atoms(part)
    elif isinstance(cond, Not):
        yield from _condition_atoms(cond.part)
    elif isinstance(cond, Imply):
        yield from _condition_atoms(cond.antecedent)
        yield from _condition_atoms(cond.consequent)
    elif isinstance(cond, (Exists, Forall)):
        yield from _condition_atoms(cond.body)


def check_facts(problem: PDDLStreamProblem) -> None:
    """Every initial fact and goal atom uses a predicate the domain or the stream file declares,
    with its arity (a ValueError naming the fact otherwise): a misspelt or mis-cased predicate
    would otherwise only make the goal unreachable."""
    arities = declared_arities(problem)

    def problem_of(what: str, atom: Atom) -> str | None:
        pred = atom.predicate
        if pred == "=":
            return None
        known = arities.get(pred)
        if known is None:
            hint = " (predicate names are lower-case)" if pred.lower() in arities else ""
            return (
                f"{what} {atom}: unknown predicate {pred!r}, declared neither in the domain's"
                f" :predicates nor in the stream file{hint}"
            )
        if len(atom.args) not in known:
            expected = " or ".join(str(n) for n in sorted(known))
            return (
                f"{what} {atom}: predicate {pred!r} takes {expected} argument(s), "
                f"given {len(atom.args)}"
            )
        return None

    # only the bad initial facts are sorted (for a message that is the same in every run):
    # sorting a large initial state by name took longer than checking it
    bad = []
    for a in problem.init:
        known = arities.get(a.predicate)
        if (known is None or len(a.args) not in known) and a.predicate != "=":
            bad.append(a)
    bad.sort(key=str)
    problems = [p for a in bad[:5] if (p := problem_of("initial fact", a)) is not None]
    for atom in _condition_atoms(problem.goal):
        if len(problems) >= 5:
            break
        p = problem_of("goal atom", atom)
        if p is not None:
            problems.append(p)
    if problems:
        raise ValueError(f"problem {problem.name!r}: " + "; ".join(problems))


def certified_facts(skeleton: list[Any], problem: PDDLStreamProblem) -> tuple[Atom, ...]:
    """The facts the skeleton's stream instances certify (each stream's ``:certified`` on the
    instance's objects), in CG order (none for a stream the stream file does not declare: a
    search space of its own making)."""
    schemas = {s.name: s for s in problem.streams.streams}
    out: list[Atom] = []
    for a in skeleton:
        for inst in a.streams:
            schema = schemas.get(inst.stream)
            if schema is None:
                continue
            names = dict(zip(schema.inputs, inst.inputs, strict=True))
            names.update(zip(schema.outputs, inst.outputs, strict=True))
            out.extend(
                Atom(c.predicate, tuple(names.get(x, x) for x in c.args)) for c in schema.certified
            )
    return tuple(out)


def path_states(node: Any) -> list[Any]:
    """The state each action of ``node``'s skeleton is applied in, in order."""
    states = []
    n = node
    while n.parent is not None:
        states.append(n.parent.state)
        n = n.parent
    states.reverse()
    return states


def bind_plan(
    skeleton: list[Any], bindings: dict[str, Any], problem: PDDLStreamProblem
) -> list[BoundAction]:
    """The skeleton with every parameter bound to a concrete value."""
    plan = []
    for a in skeleton:
        values = {
            p: (bindings[x] if is_optimistic(x) else problem.value(x))
            for p, x in zip(a.parameters, a.args, strict=True)
        }
        plan.append(BoundAction(a.name, tuple(a.args), values))
    return plan


def _stop_reason(
    cancel: threading.Event | None, time_limit: float, during: str, after: str = ""
) -> tuple[LazyStatus, str]:
    """The status and message of a run stopped ``during`` something: cancelled or out of time."""
    if cancel is not None and cancel.is_set():
        return "cancelled", f"cancelled {during}"
    return "deadline", f"time limit of {time_limit:g} s reached {during}{after}"


def space_heuristic(config: LazyConfig) -> str:
    """The h the search space is built with: ``config.heuristic`` for A*, "zero" for LevinTS
    (f = d0/π̄ reads no h; building the optimistic relaxed problem would only spend the time
    limit, half a second on a problem with fifty objects)."""
    return "zero" if config.priority == "levints" else config.heuristic


def lazy(
    problem: PDDLStreamProblem,
    config: LazyConfig = LazyConfig(),
    *,
    time_limit: float = 60.0,
    seed: int = 0,
    cancel: threading.Event | None = None,
    on_event: EventCallback | None = None,
    feasibility: Feasibility | None = None,  # Φ to start from, else empty
    started: float | None = None,  # time.perf_counter() when the time limit began; None: now
) -> LazyResult:
    """Algorithm 1 on ``problem``; see the module docstring."""
    if started is None:
        started = time.perf_counter()  # the time limit includes building the search space
    check_stream_map(problem)
    check_facts(problem)
    ActionCosts.of(problem)  # a cost function without a Python function: named before search
    relay = ExpansionRelay() if on_event is not None else None
    deadline = started + time_limit

    def should_stop() -> bool:
        return (cancel is not None and cancel.is_set()) or time.perf_counter() >= deadline

    try:
        space = SkeletonSpace(
            problem, heuristic=space_heuristic(config), on_expand=relay, should_stop=should_stop
        )
    except Interrupted:
        stats = LazyStats(total_seconds=time.perf_counter() - started)
        status, message = _stop_reason(cancel, time_limit, "while building the search space")
        return LazyResult(status, None, stats, message)
    return lazy_on_space(
        space,
        problem,
        config,
        time_limit=time_limit,
        seed=seed,
        cancel=cancel,
        on_event=on_event,
        feasibility=feasibility,
        relay=relay,
        started=started,
    )


def lazy_on_space(
    space: Any,
    problem: PDDLStreamProblem,
    config: LazyConfig,
    *,
    time_limit: float = 60.0,
    seed: int = 0,
    cancel: threading.Event | None = None,
    on_event: EventCallback | None = None,
    feasibility: Feasibility | None = None,
    relay: ExpansionRelay | None = None,
    started: float | None = None,
) -> LazyResult:
    """Algorithm 1 over a given search space (a SkeletonSpace, or any space with its interface:
    nodes with node_id, parent, action, depth, skeleton(); children memoised; expansions and
    generated counters).  ``relay`` is the space's on_expand hook, for node_expanded events;
    ``started`` (a ``time.perf_counter()`` value) is when the time limit began to run."""
    clock = Clock(time.perf_counter() if started is None else started, time_limit, cancel)
    run = set_up(space, problem, config, clock, seed, on_event, feasibility, relay)
    run.attach()
    try:
        while True:  # while not timed out
            if run.should_stop():
                return run.stopped("search")
            found = run.search_skeleton()  # π := search(n0, G, f)
            if isinstance(found, LazyResult):  # stopped, or π = null
                return found
            rr = run.refine(found)  # x := refine(π, N_max, Φ)
            if rr.sampler_error is not None:
                return run.sampler_failed()
            if rr.stopped:
                return run.stopped("refinement")
            if rr.bindings is not None:  # x ≠ null: return π(x)
                return run.solved(found, rr.bindings)
            run.failed(found, rr)
            if config.max_skeletons is not None and run.stats.skeletons >= config.max_skeletons:
                return run.finish(
                    "max_skeletons",
                    None,
                    f"refinement failed for all {run.stats.skeletons} skeleton(s) allowed"
                    f"{run.last_failure}",
                )
            run.feedback(found)  # use Φ to update f
    finally:
        run.detach()


# ---------------------------------------------------------------------------
# Set-up: what the loop reads


SearchRoutine = Callable[[Callable[[], bool]], SearchResult[Any]]
"""One call of the skeleton search routine from the root: ``search(should_stop)``."""


@dataclass(frozen=True)
class Clock:
    """The run's time limit: ``time_limit`` seconds from ``start`` (a ``time.perf_counter()``
    value), or until ``cancel`` is set."""

    start: float
    time_limit: float
    cancel: threading.Event | None

    @property
    def deadline(self) -> float:
        return self.start + self.time_limit


def policy_for(config: LazyConfig, problem: PDDLStreamProblem) -> Policy | None:
    """LevinTS's policy π (``POLICIES``, by ``config.policy``); None for A*."""
    if config.priority != "levints":
        return None
    return get_policy(config.policy, problem, config.model, config.policy_mix)


def feedback_cost_heuristic(
    config: LazyConfig, space: Any, table: Feasibility
) -> FeedbackCostHeuristic | None:
    """A*'s h with the feedback costs 1/φ in the relaxed operators (``heuristic_costs`` =
    "feedback", with feedback on and an h that takes operator costs); None: the space's h."""
    if config.heuristic_costs not in ("unit", "feedback"):
        raise ValueError(
            f"unknown heuristic_costs {config.heuristic_costs!r}; choose unit or feedback"
        )
    optimistic = getattr(space, "optimistic", None)
    if (
        config.heuristic_costs == "feedback"
        and config.priority == "astar"
        and config.feedback
        and optimistic is not None
        and optimistic.supports_costs
    ):
        return FeedbackCostHeuristic(space, table)
    return None


class PolicyOnlySearch:
    """The ablation "policy-only" (module docstring): the first call is one Beam_1 pass (the
    argmax-π̄ child at each step, no backtracking); every later call returns the same result
    at no cost, so Algorithm 1 refines that one skeleton for the rest of the run.  A pass that
    was stopped is not kept (the run ends anyway)."""

    def __init__(self, space: Any, priority: LazyPriority) -> None:
        self.space = space
        self.priority = priority
        self.rollout: SearchResult[Any] | None = None

    def __call__(self, should_stop: Callable[[], bool]) -> SearchResult[Any]:
        if self.rollout is None:
            res = beam_search(self.space, self.priority, 1, should_stop=should_stop)
            if res.status == "stopped":
                return res
            self.rollout = res
            return res
        r = self.rollout
        return SearchResult(r.node, r.status, 0, 0, 0.0, r.pruned)


def search_routine(config: LazyConfig, space: Any, priority: LazyPriority) -> SearchRoutine:
    """The skeleton search routine of ``config.search``: best-first ("bfs"), Beam_W ("beam") or
    the policy-only rollout ("policy_only", LevinTS only)."""
    if config.search == "policy_only":
        if config.priority != "levints":
            raise ValueError(
                "search 'policy_only' follows LevinTS's policy π̄: it needs priority levints, "
                f"got {config.priority!r}"
            )
        return PolicyOnlySearch(space, priority)
    if config.search == "beam":
        width = config.beam_width
        beam = widening_beam_search if config.beam_widening else beam_search

        def search(should_stop: Callable[[], bool]) -> SearchResult[Any]:
            return beam(space, priority, width, should_stop=should_stop)

    elif config.search == "bfs":
        tie_break = None  # a warm start's prior orders ties in f (LazyAStarPriority.tie_break)
        if isinstance(priority, LazyAStarPriority) and priority.breaks_ties:
            tie_break = priority.tie_break

        def search(should_stop: Callable[[], bool]) -> SearchResult[Any]:
            return best_first_search(space, priority, should_stop=should_stop, tie_break=tie_break)

    else:
        raise ValueError(
            f"unknown search routine {config.search!r}; choose bfs, beam or policy_only"
        )
    return search


def stop_check(clock: Clock, freezer: GCFreezer) -> Callable[[], bool]:
    """``should_stop``: the deadline or the cancel flag; each poll ticks the GC freezer."""
    cancel, deadline = clock.cancel, clock.deadline

    def should_stop() -> bool:
        freezer.tick()
        return (cancel is not None and cancel.is_set()) or time.perf_counter() >= deadline

    return should_stop


def node_expanded_events(
    emitter: Emitter, priority: LazyPriority
) -> Callable[[Any, list[Any]], None]:
    """The relay's callback: a ``NodeExpanded`` event per expansion, with the node's priority."""

    def on_expand(node: Any, children: list[Any]) -> None:
        emitter.emit(
            NodeExpanded(
                node_id=node.node_id,
                parent_id=None if node.parent is None else node.parent.node_id,
                action=None if node.action is None else str(node.action),
                depth=node.depth,
                priority=_finite(priority(node)),
                children=len(children),
            )
        )

    return on_expand


def set_up(
    space: Any,
    problem: PDDLStreamProblem,
    config: LazyConfig,
    clock: Clock,
    seed: int,
    on_event: EventCallback | None,
    feasibility: Feasibility | None,
    relay: ExpansionRelay | None,
) -> Run:
    """Everything Algorithm 1's loop reads; ValueError for an unknown option of ``config``."""
    table = feasibility if feasibility is not None else InMemoryFeasibility()
    emitter = Emitter(on_event)
    rng = random.Random(seed)
    pool = SamplerPool(run_stream_map(problem))
    policy = policy_for(config, problem)
    costed_h = feedback_cost_heuristic(config, space, table)
    # a warm start's prior weighs more where h learns it (``phi_with_prior``)
    table.resolve_prior_strength(PRIOR_STRENGTH_SEEN if costed_h is not None else PRIOR_STRENGTH)
    costs = ActionCosts.of(problem)
    fluents = FluentStreams(
        problem, getattr(space, "key_of", str), getattr(space, "negated_tests", {}).values()
    )
    priority = make_lazy_priority(
        config.priority,
        space,
        table,
        feedback=config.feedback,
        policy=policy,
        heuristic=costed_h,
        action_cost=None if costs.unit else costs.search_cost,
        instance_keys=fluent_keys(fluents) if fluents else None,
    )
    search = search_routine(config, space, priority)
    freezer = GCFreezer()
    return Run(
        space=space,
        problem=problem,
        config=config,
        clock=clock,
        table=table,
        emitter=emitter,
        rng=rng,
        pool=pool,
        priority=priority,
        costed_h=costed_h,
        search=search,
        freezer=freezer,
        should_stop=stop_check(clock, freezer),
        relay=relay,
        errors=SamplerErrors(limit=config.max_sampler_errors),
        costs=costs,
        fluents=fluents if fluents else None,
        replay=SampleReplay(table, problem.codec, replay=config.replay),
        partials=PartialGroundings() if config.keep_groundings else None,
    )


def fluent_keys(fluents: FluentStreams) -> Callable[[Any], list[str]]:
    """The CG keys of the stream instances of the action leading to a node, each fluent
    stream's with the facts of the state the action is applied in (the parent's)."""

    def keys(node: Any) -> list[str]:
        return fluents.keys(node.action, node.parent.state)

    return keys


class Skeleton(NamedTuple):
    """A skeleton π the search returned: its goal node, its actions and its number in the run."""

    node: Any
    actions: list[Any]
    skeleton_id: int


@dataclass
class Run:
    """One run of Algorithm 1: its set-up (``set_up``) and the steps of its loop."""

    space: Any
    problem: PDDLStreamProblem
    config: LazyConfig
    clock: Clock
    table: Feasibility
    emitter: Emitter
    rng: random.Random
    pool: SamplerPool
    priority: LazyPriority
    costed_h: FeedbackCostHeuristic | None
    search: SearchRoutine
    freezer: GCFreezer
    should_stop: Callable[[], bool]
    relay: ExpansionRelay | None
    stats: LazyStats = field(default_factory=LazyStats)
    last_failure: str = ""  # "; the last refinement failed at action ..." for the messages
    errors: SamplerErrors = field(default_factory=SamplerErrors)  # the run's sampler errors
    has_stop: bool = False  # whether the space polls should_stop within expansions
    costs: ActionCosts | None = None  # the actions' costs (None: one per action)
    fluents: FluentStreams | None = None  # the fluent streams (None: there are none)
    # Φ's samples: a warm start's replayed, this run's kept (lazytamp.planner.lazy.replay)
    replay: SampleReplay | None = None
    # the partial groundings kept across refinements (None: LazyConfig.keep_groundings off)
    partials: PartialGroundings | None = None

    def attach(self) -> None:
        """Wire the run into the space: node_expanded events, and ``should_stop`` polled within
        long expansions (``SkeletonSpace.should_stop``)."""
        if self.relay is not None and self.emitter.active:
            self.relay.callback = node_expanded_events(self.emitter, self.priority)
        self.has_stop = hasattr(self.space, "should_stop")
        if self.has_stop:
            self.space.should_stop = self.should_stop

    def detach(self) -> None:
        """Undo ``attach`` and unfreeze the collector (also after an exception)."""
        if self.relay is not None:
            self.relay.callback = None
        self.freezer.release()
        if self.has_stop:
            self.space.should_stop = None

    def finish(
        self, status: LazyStatus, plan: list[BoundAction] | None, message: str
    ) -> LazyResult:
        """The run's result, with the space's counters and the elapsed time in its stats."""
        if self.relay is not None:
            self.relay.callback = None
        stats = self.stats
        stats.expansions = int(getattr(self.space, "expansions", 0))
        stats.generated = int(getattr(self.space, "generated", 0))
        stats.total_seconds = time.perf_counter() - self.clock.start
        errors = self.errors
        if errors.count and status not in ("solved", "sampler_error"):
            message += f"; {errors.count} sampler error(s), the first: {errors.first}"
        return LazyResult(status, plan, stats, message)

    def sampler_failed(self) -> LazyResult:
        """The result of a run stopped by more sampler errors than the config tolerates."""
        errors = self.errors
        tolerated = self.config.max_sampler_errors
        if errors.count > 1:
            message = (
                f"stopped after {errors.count} sampler errors (max_sampler_errors={tolerated});"
                f" the first: {errors.first}"
            )
        else:
            message = f"sampler error: {errors.first}"
        return self.finish("sampler_error", None, message)

    def stopped(self, where: str) -> LazyResult:
        """The result of a run cancelled or out of time during ``where``."""
        after = f" after {self.stats.skeletons} skeleton(s)"
        status, message = _stop_reason(
            self.clock.cancel, self.clock.time_limit, f"during {where}", after
        )
        return self.finish(status, None, message)

    def search_skeleton(self) -> Skeleton | LazyResult:
        """π := search(n0, G, f): the next skeleton, or the result when the search was stopped or
        the space is exhausted (π = null)."""
        stats = self.stats
        t_search = time.perf_counter()
        try:
            res = self.search(self.should_stop)
        except Interrupted:  # within one node expansion
            stats.search_seconds += time.perf_counter() - t_search
            return self.stopped("search")
        stats.search_seconds += res.seconds
        if res.status == "stopped":
            return self.stopped("search")
        if res.node is None:
            where = "the search space is exhausted"
            if res.pruned:  # Beam_W prunes: its pass died, the tree may not be exhausted
                width = 1 if self.config.search == "policy_only" else self.config.beam_width
                where = (
                    f"the Beam_{width} pass ended without a goal (at a dead end or at states"
                    " it had expanded)"
                )
            elif self.config.search == "beam" and self.config.beam_widening:
                where = "the search space is exhausted (a widened Beam pass dropped no open node)"
            return self.finish(
                "no_skeleton",
                None,
                f"no (further) action skeleton: {where} after "
                f"{stats.skeletons} skeleton(s){self.last_failure}{self.unreachable()}",
            )
        node = res.node
        found = Skeleton(node, node.skeleton(), stats.skeletons)
        stats.skeletons += 1
        em = self.emitter
        if em.active:
            em.emit(
                SkeletonFound(
                    skeleton_id=found.skeleton_id,
                    node_id=node.node_id,
                    actions=[str(a) for a in found.actions],
                    cg=node.cg.to_json(),
                )
            )
            em.emit(RefinementStarted(skeleton_id=found.skeleton_id))
        return found

    def unreachable(self) -> str:
        """For the no_skeleton message: the goal facts that no action or stream plan achieves
        even in the optimistic relaxed problem (built now when the space has none: LevinTS);
        "" when each is reached, the space is not a skeleton space or time ran out."""
        if not hasattr(self.space, "optimistic"):
            return ""
        optimistic = self.space.optimistic
        try:
            if optimistic is None:
                optimistic = OptimisticHeuristic(self.problem, "goalcount", self.should_stop)
        except Interrupted:
            return ""
        missing = unreachable_goals(optimistic, self.problem.goal)
        if not missing:
            return ""
        shown = " ".join(str(a) for a in missing[:5])
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        return (
            f"; no action or stream plan achieves the goal fact(s) {shown}{more}, not even in"
            " the optimistic relaxed problem (delete effects and negative preconditions ignored)"
        )

    def refine(self, skeleton: Skeleton) -> RefinementResult:
        """x := refine(π, N_max, Φ) (Algorithm "Skeleton Refinement"), counted in the stats."""
        t0 = time.perf_counter()
        rr = refine_detailed(
            skeleton.actions,
            self.config.n_max,
            self.table,
            self.problem,
            pool=self.pool,
            rng=self.rng,
            should_stop=self.should_stop,
            emitter=self.emitter,
            skeleton_id=skeleton.skeleton_id,
            errors=self.errors,
            fluents=self.fluents,
            states=None if self.fluents is None else path_states(skeleton.node),
            replay=self.replay,
            partials=self.partials,
        )
        stats = self.stats
        stats.refine_seconds += time.perf_counter() - t0
        stats.stream_evaluations += rr.evaluations
        if self.replay is not None:
            replay = self.replay
            stats.samples_replayed = replay.replayed
            stats.samples_kept = replay.kept
            stats.samples_refused = replay.refused
        return rr

    def solved(self, skeleton: Skeleton, bindings: dict[str, Any]) -> LazyResult:
        """return π(x): the skeleton with its parameters bound (without the skeleton search's
        goal action, ``lazytamp.planner.lazy.skeleton.GOAL_ACTION``, which a goal that negates
        a certified atom ends it with)."""
        actions = [a for a in skeleton.actions if a.name != GOAL_ACTION]
        plan = bind_plan(actions, bindings, self.problem)
        cost = float(len(plan)) if self.costs is None else self.costs.plan_cost(plan)
        if self.emitter.active:
            self.emitter.emit(
                Solved(skeleton_id=skeleton.skeleton_id, actions=[str(a) for a in actions])
            )
        result = self.finish(
            "solved",
            plan,
            f"solved by skeleton #{skeleton.skeleton_id + 1} ({len(actions)} actions, cost "
            f"{cost:g}) after {self.stats.stream_evaluations} stream evaluations",
        )
        result.cost = cost
        result.bindings = dict(bindings)
        result.certified = certified_facts(skeleton.actions, self.problem)
        return result

    def failed(self, skeleton: Skeleton, rr: RefinementResult) -> None:
        """Note where the refinement of ``skeleton`` failed (for the messages and the events)."""
        actions = skeleton.actions
        failed = rr.failed_index if rr.failed_index is not None else 0
        failed_action = str(actions[failed]) if actions else ""
        self.last_failure = f"; the last refinement failed at action {failed} {failed_action}"
        if self.emitter.active:
            self.emitter.emit(
                RefinementFailed(
                    skeleton_id=skeleton.skeleton_id, action_index=failed, action=failed_action
                )
            )

    def feedback(self, skeleton: Skeleton) -> None:
        """Use Φ to update f: the failed stream instances enter the costed h, and the priorities
        that read this skeleton's stream instances are recomputed over the kept tree."""
        if self.costed_h is not None:
            self.costed_h.register(skeleton.node)  # its failed stream instances now cost in h too
        if self.config.feedback:
            # Φ changed, only for this skeleton's stream instances (A* re-reads just the costs
            # with those keys)
            changed = {inst.key for a in skeleton.actions for inst in a.streams}
            if self.fluents is not None:
                n = skeleton.node
                while n.parent is not None:
                    changed.update(self.fluents.keys(n.action, n.parent.state))
                    n = n.parent
            self.priority.invalidate(changed)
