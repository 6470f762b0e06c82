"""Algorithm 1 of the paper ("Lazy Bi-Level Search"): search -> refine -> feedback.

    def LAZY(n0, G, search, f)
      Φ = ∅                                  # feasibility statistics
      while not timed out
        π := search(n0, G, f)                # an action skeleton achieving G
        if π = null: break
        x := refine(π, N_max, Φ)             # maintains fail/success counts in Φ
        if x ≠ null: return π(x)
        use Φ to update f                    # feedback

One ``SkeletonSpace`` (the search tree) lives for the whole run: its children are
memoised, so each iteration reruns the search routine (best-first or Beam_W,
planner.search) from the root over the cached tree and only the priorities
(planner.priority), recomputed from the updated Φ, differ.  Refinement is
planner.refine; Φ is planner.feasibility.

Deadline and cancel flag: the time limit runs from ``started`` (default: the call; a caller
that builds the problem first passes the moment it began) and covers building the search
space.  ``should_stop`` is polled between search steps and refinement evaluations, inside
the construction of the optimistic relaxed task and within each node expansion (once per
action binding: ``lazytamp.planner.lazy.lifted.Interrupted``), and a long sampler can poll it through
``lazytamp.planner.samplers.stop_requested()``; so a run ends within a fraction of a second of its
deadline unless one sampler call ignores it.

Garbage collector: a large search tree holds millions of GC-tracked objects (nodes, actions,
stream instances, fact sets), and each full collection of CPython's cyclic collector walks all
of them (over 1 s with 80,000 generated nodes, about a quarter of the run).  So the run calls
``gc.freeze()`` every few thousand deadline polls (``GCFreezer``): what exists then is left out
of later collections, which only see what is newer; ``gc.unfreeze()`` when the run ends (also
on an exception) hands everything back.  Process-wide, so a caller that froze objects itself
before the run finds them unfrozen afterwards.

CONTRACT FILE: the dataclasses and the signature of ``lazy`` below are the
interface other parts (server, domains, CLI) build against; fields may be added,
not removed or renamed.
"""

from __future__ import annotations

import gc
import math
import random
import threading
import time
from collections.abc import Callable
from typing import Any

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
from lazytamp.planner.lazy.feasibility import InMemoryFeasibility
from lazytamp.planner.lazy.lifted import Interrupted
from lazytamp.planner.lazy.optimistic import FeedbackCostHeuristic
from lazytamp.planner.lazy.priority import make_lazy_priority
from lazytamp.planner.lazy.refine import refine_detailed
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.policy import get_policy
from lazytamp.planner.samplers import SamplerPool
from lazytamp.planner.search import SearchResult, beam_search, best_first_search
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
    """Every declared stream has a sampler (a ValueError naming the missing ones otherwise)."""
    missing = [s.name for s in problem.streams.streams if s.name not in problem.stream_map]
    if missing:
        raise ValueError(
            f"stream map of {problem.name!r} has no sampler for stream(s): {', '.join(missing)}"
        )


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


def lazy(
    problem: PDDLStreamProblem,
    config: LazyConfig = LazyConfig(),
    *,
    time_limit: float = 60.0,
    seed: int = 0,
    cancel: threading.Event | None = None,
    on_event: EventCallback | None = None,
    feasibility: Any
    | None = None,  # a planner.feasibility.Feasibility to start from (Φ), else empty
    started: float | None = None,  # time.perf_counter() when the time limit began; None: now
) -> LazyResult:
    """Algorithm 1 on ``problem``; see the module docstring."""
    if started is None:
        started = time.perf_counter()  # the time limit includes building the search space
    check_stream_map(problem)
    relay = ExpansionRelay() if on_event is not None else None
    deadline = started + time_limit

    def should_stop() -> bool:
        return (cancel is not None and cancel.is_set()) or time.perf_counter() >= deadline

    try:
        space = SkeletonSpace(
            problem, heuristic=config.heuristic, on_expand=relay, should_stop=should_stop
        )
    except Interrupted:
        stats = LazyStats(total_seconds=time.perf_counter() - started)
        if cancel is not None and cancel.is_set():
            return LazyResult("cancelled", None, stats, "cancelled while building the search space")
        return LazyResult(
            "deadline",
            None,
            stats,
            f"time limit of {time_limit:g} s reached while building the search space",
        )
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
    feasibility: Any | None = None,
    relay: ExpansionRelay | None = None,
    started: float | None = None,
) -> LazyResult:
    """Algorithm 1 over a given search space (a SkeletonSpace, or any space with its interface:
    nodes with node_id, parent, action, depth, skeleton(); children memoised; expansions and
    generated counters).  ``relay`` is the space's on_expand hook, for node_expanded events;
    ``started`` (a ``time.perf_counter()`` value) is when the time limit began to run."""
    start = time.perf_counter() if started is None else started
    deadline = start + time_limit
    table = feasibility if feasibility is not None else InMemoryFeasibility()
    em = Emitter(on_event)
    rng = random.Random(seed)
    pool = SamplerPool(problem.stream_map)
    stats = LazyStats()
    policy = get_policy(config.policy, problem) if config.priority == "levints" else None
    if config.heuristic_costs not in ("unit", "feedback"):
        raise ValueError(
            f"unknown heuristic_costs {config.heuristic_costs!r}; choose unit or feedback"
        )
    costed_h: FeedbackCostHeuristic | None = None
    optimistic = getattr(space, "optimistic", None)
    if (
        config.heuristic_costs == "feedback"
        and config.priority == "astar"
        and config.feedback
        and optimistic is not None
        and optimistic.supports_costs
    ):
        costed_h = FeedbackCostHeuristic(space, table)
    priority = make_lazy_priority(
        config.priority, space, table, feedback=config.feedback, policy=policy, heuristic=costed_h
    )
    if config.search == "beam":
        width = config.beam_width

        def search(should_stop: Callable[[], bool]) -> SearchResult:
            return beam_search(space, priority, width, should_stop=should_stop)
    elif config.search == "bfs":

        def search(should_stop: Callable[[], bool]) -> SearchResult:
            return best_first_search(space, priority, should_stop=should_stop)
    else:
        raise ValueError(f"unknown search routine {config.search!r}; choose bfs or beam")

    if relay is not None and em.active:

        def on_expand(node: Any, children: list[Any]) -> None:
            em.emit(
                NodeExpanded(
                    node_id=node.node_id,
                    parent_id=None if node.parent is None else node.parent.node_id,
                    action=None if node.action is None else str(node.action),
                    depth=node.depth,
                    priority=_finite(priority(node)),
                    children=len(children),
                )
            )

        relay.callback = on_expand

    freezer = GCFreezer()

    def should_stop() -> bool:
        freezer.tick()
        return (cancel is not None and cancel.is_set()) or time.perf_counter() >= deadline

    # the space polls it within long expansions (SkeletonSpace.should_stop)
    has_stop = hasattr(space, "should_stop")
    if has_stop:
        space.should_stop = should_stop

    def finish(status: LazyStatus, plan: list[BoundAction] | None, message: str) -> LazyResult:
        if relay is not None:
            relay.callback = None
        stats.expansions = int(getattr(space, "expansions", 0))
        stats.generated = int(getattr(space, "generated", 0))
        stats.total_seconds = time.perf_counter() - start
        return LazyResult(status, plan, stats, message)

    def stopped(where: str) -> LazyResult:
        if cancel is not None and cancel.is_set():
            return finish("cancelled", None, f"cancelled during {where}")
        return finish(
            "deadline",
            None,
            f"time limit of {time_limit:g} s reached during {where} "
            f"after {stats.skeletons} skeleton(s)",
        )

    try:
        last_failure = ""
        while True:
            if should_stop():
                return stopped("search")
            t_search = time.perf_counter()
            try:
                res = search(should_stop)
            except Interrupted:  # within one node expansion
                stats.search_seconds += time.perf_counter() - t_search
                return stopped("search")
            stats.search_seconds += res.seconds
            if res.status == "stopped":
                return stopped("search")
            if res.node is None:
                return finish(
                    "no_skeleton",
                    None,
                    f"no (further) action skeleton: the search space is exhausted after "
                    f"{stats.skeletons} skeleton(s){last_failure}",
                )
            node = res.node
            skeleton = node.skeleton()
            skeleton_id = stats.skeletons
            stats.skeletons += 1
            if em.active:
                em.emit(
                    SkeletonFound(
                        skeleton_id=skeleton_id,
                        node_id=node.node_id,
                        actions=[str(a) for a in skeleton],
                        cg=node.cg.to_json(),
                    )
                )
                em.emit(RefinementStarted(skeleton_id=skeleton_id))
            t0 = time.perf_counter()
            rr = refine_detailed(
                skeleton,
                config.n_max,
                table,
                problem,
                pool=pool,
                rng=rng,
                should_stop=should_stop,
                emitter=em,
                skeleton_id=skeleton_id,
            )
            stats.refine_seconds += time.perf_counter() - t0
            stats.stream_evaluations += rr.evaluations
            if rr.stopped:
                return stopped("refinement")
            if rr.bindings is not None:
                plan = bind_plan(skeleton, rr.bindings, problem)
                if em.active:
                    em.emit(Solved(skeleton_id=skeleton_id, actions=[str(a) for a in skeleton]))
                return finish(
                    "solved",
                    plan,
                    f"solved by skeleton #{skeleton_id + 1} ({len(skeleton)} actions) after "
                    f"{stats.stream_evaluations} stream evaluations",
                )
            failed = rr.failed_index if rr.failed_index is not None else 0
            failed_action = str(skeleton[failed]) if skeleton else ""
            last_failure = f"; the last refinement failed at action {failed} {failed_action}"
            if em.active:
                em.emit(
                    RefinementFailed(
                        skeleton_id=skeleton_id, action_index=failed, action=failed_action
                    )
                )
            if config.max_skeletons is not None and stats.skeletons >= config.max_skeletons:
                return finish(
                    "max_skeletons",
                    None,
                    f"refinement failed for all {stats.skeletons} skeleton(s) allowed{last_failure}",
                )
            if costed_h is not None:
                costed_h.register(node)  # its failed stream instances now cost in h too
            if config.feedback:
                # Φ changed, only for this skeleton's stream instances: recompute the
                # priorities over the kept tree (A* re-reads just the costs with those keys)
                priority.invalidate({inst.key for a in skeleton for inst in a.streams})
    finally:
        freezer.release()
        if has_stop:
            space.should_stop = None
