"""Classical planning: the grounded task as a search space for the appendix's routines.

Paper, Section "Skeleton Search Routines and their Priority Functions" and the
appendix listings "Best-first search" / "Beam Search": ``ClassicalSpace`` is the
``SearchSpace`` (root n0, children C(n), goal test, state key) of a grounded PDDL
task (``lazytamp.planner.classical.grounding``), with T from
``lazytamp.planner.classical.successors``.  ``plan`` grounds a domain and problem, builds a
generic priority (``lazytamp.planner.search.priority``: A*, greedy, weighted A*) on a
heuristic (``lazytamp.planner.heuristics.relaxed``, cached per state) and runs the search
routine chosen by name (``lazytamp.planner.search.SEARCH_ROUTINES``: best-first or Beam_W).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from lazytamp.planner.classical.grounding import GroundTask, ground
from lazytamp.planner.classical.state import State
from lazytamp.planner.classical.successors import CompiledOperator, Successors
from lazytamp.planner.deadline import Interrupted, Poll, StopCheck, time_limit_check
from lazytamp.planner.heuristics.relaxed import make_state_heuristic
from lazytamp.planner.pddl.model import Domain, Problem
from lazytamp.planner.search import SEARCH_ROUTINES, SearchStatus
from lazytamp.planner.search.priority import make_priority


class Node:
    """A search node: state, parent, the operator that led here, path cost g, depth."""

    __slots__ = ("state", "parent", "op", "g", "depth")

    def __init__(
        self,
        state: State,
        parent: Node | None,
        op: CompiledOperator | None,
        g: float,
        depth: int,
    ) -> None:
        self.state = state
        self.parent = parent
        self.op = op
        self.g = g
        self.depth = depth

    def path(self) -> list[CompiledOperator]:
        ops: list[CompiledOperator] = []
        n: Node | None = self
        while n is not None and n.op is not None:
            ops.append(n.op)
            n = n.parent
        ops.reverse()
        return ops


class ClassicalSpace:
    """The ``SearchSpace`` of a grounded task; ``state_key`` is the (bitset) state itself."""

    def __init__(self, task: GroundTask, should_stop: StopCheck | None = None) -> None:
        self.task = task
        self.successors = Successors(task, should_stop)

    def root(self) -> Node:
        return Node(self.successors.initial_state, None, None, 0.0, 0)

    def children(self, node: Node) -> list[Node]:
        state, g, depth = node.state, node.g, node.depth + 1
        apply = self.successors.apply
        return [
            Node(apply(state, o), node, o, g + o.cost, depth)
            for o in self.successors.generator.applicable(state)
        ]

    def is_goal(self, node: Node) -> bool:
        return self.successors.is_goal(node.state)

    @staticmethod
    def state_key(node: Node) -> State:
        return node.state


def cached_state_heuristic(
    h: Callable[[State], float], should_stop: StopCheck | None = None
) -> tuple[Callable[[Node], float], dict[State, float]]:
    """h on nodes, evaluated once per state, and its cache (its size: the evaluations).
    ``should_stop`` is asked every few evaluations (``Interrupted``): one expansion with
    thousands of children on a large task evaluates h thousands of times."""
    cache: dict[State, float] = {}
    get = cache.get
    poll = Poll(should_stop, 16)

    def hn(node: Node) -> float:
        s = node.state
        v = get(s)
        if v is None:
            poll()
            v = cache[s] = h(s)
        return v

    return hn, cache


Status = Literal["solved", "exhausted", "time-limit"]
Phase = Literal["parsing", "grounding", "heuristic", "successors", "search"]
_STATUS: dict[SearchStatus, Status] = {
    "solved": "solved",
    "exhausted": "exhausted",
    "stopped": "time-limit",
}


@dataclass
class ClassicalResult:
    plan: list[str] | None
    status: Status
    expansions: int
    generated: int
    seconds: float  # search time
    cost: float | None = None
    ground_seconds: float = 0.0
    num_operators: int = 0
    num_facts: int = 0
    extra: dict[str, int] = field(default_factory=dict)  # "evaluations": of the heuristic
    phase: Phase | None = None  # where the time limit was reached (status "time-limit")


def out_of_time(phase: Phase, start: float) -> ClassicalResult:
    """The result of a run whose time limit was reached during ``phase``."""
    return ClassicalResult(None, "time-limit", 0, 0, time.perf_counter() - start, phase=phase)


def search_task(
    task: GroundTask,
    *,
    search: str = "bfs",
    beam_width: int = 1,
    priority: str = "gbfs",
    heuristic: str = "hadd",
    weight: float = 2.0,
    time_limit: float | None = None,
    should_stop: StopCheck | None = None,
) -> ClassicalResult:
    """Search a grounded task (see ``plan``); ``time_limit`` seconds from now, or
    ``should_stop`` (a deadline set before, e.g. when parsing began), bound building the
    heuristic and the search."""
    start = time.perf_counter()
    if should_stop is None:
        should_stop = time_limit_check(time_limit)
    try:
        state_h = make_state_heuristic(heuristic, task, should_stop)
    except Interrupted:
        return out_of_time("heuristic", start)
    try:
        space = ClassicalSpace(task, should_stop)
    except Interrupted:
        return out_of_time("successors", start)
    h, evaluated = cached_state_heuristic(state_h, should_stop)
    f = make_priority(priority, h, weight=weight)
    routine = SEARCH_ROUTINES.get(search)
    try:
        result = routine(space, f, beam_width=beam_width, should_stop=should_stop)
    except Interrupted:  # within one expansion, evaluating h on its children
        return out_of_time("search", start)
    status = _STATUS[result.status]
    plan_names = cost = None
    if result.node is not None:
        path = result.node.path()
        plan_names = [o.name for o in path]
        cost = math.fsum(o.cost for o in path)
    return ClassicalResult(
        plan_names,
        status,
        result.expansions,
        result.generated,
        result.seconds,
        cost,
        task.seconds,
        len(task.operators),
        task.num_facts,
        {"evaluations": len(evaluated)},
        "search" if status == "time-limit" else None,
    )


def plan(
    domain: Domain,
    problem: Problem,
    search: str = "bfs",
    beam_width: int = 1,
    priority: str = "gbfs",
    heuristic: str = "hadd",
    time_limit: float | None = None,
    *,
    weight: float = 2.0,
    should_stop: StopCheck | None = None,
) -> ClassicalResult:
    """Ground ``problem`` and search it; ``plan`` is the IPC action list or None.  The time
    limit (or ``should_stop``) covers grounding, building the heuristic and the search."""
    start = time.perf_counter()
    if should_stop is None:
        should_stop = time_limit_check(time_limit, start)
    try:
        task = ground(domain, problem, should_stop=should_stop)
    except Interrupted:
        return out_of_time("grounding", start)
    return search_task(
        task,
        search=search,
        beam_width=beam_width,
        priority=priority,
        heuristic=heuristic,
        weight=weight,
        should_stop=should_stop,
    )
