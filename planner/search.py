"""Skeleton search routines: best-first search and Beam_W, exactly as the paper's appendix.

Paper, Section "Skeleton Search Routines and their Priority Functions" and the
appendix listings "Best-first search" and "Beam Search".  Both run over a
``SearchSpace`` (root, children, goal test, state key) so the classical planner
and LAZY share them; the priority ``f`` is any callable on nodes returning a
comparable value (lower is better; ``math.inf`` prunes the node, as for a dead
end under h_add).

Closed-list semantics follow the listings: the goal test and the closed test
happen when a node is *popped*, and a state enters ``closed`` once its node has
been expanded.  In best-first search a child whose state is already closed is
not pushed: the listing would push it and skip it on popping, so the returned
node is the same and the priority is not computed in vain.  Beam_W keeps the
listing literally (closed children are pushed and take a place in the beam).
The listing's ``Q_W := Q ∪ {n}`` is read as the evident ``Q_W := Q_W ∪ {n}``.
Ties in priority are broken first-in first-out.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from typing import Any, Generic, Literal, Protocol, TypeVar

N = TypeVar("N")


class SearchSpace(Protocol[N]):
    """What a search routine needs of a problem (the appendix's n0, C(n), T(n) and G)."""

    def root(self) -> N: ...

    def children(self, node: N) -> Iterable[N]: ...

    def is_goal(self, node: N) -> bool: ...

    def state_key(self, node: N) -> Hashable: ...


Priority = Callable[[Any], Any]
SearchStatus = Literal["solved", "exhausted", "stopped"]


@dataclass
class SearchResult(Generic[N]):
    node: N | None
    status: SearchStatus
    expansions: int  # nodes whose children were generated
    generated: int  # children generated
    seconds: float


def best_first_search(
    space: SearchSpace[N],
    priority: Priority,
    *,
    should_stop: Callable[[], bool] | None = None,
) -> SearchResult[N]:
    """Appendix listing "Best-first search": pop argmin f, goal test, closed test, expand."""
    start = time.perf_counter()
    closed: set[Hashable] = set()
    root = space.root()
    fringe: list[tuple[Any, int, N]] = []
    tie = 0
    f0 = priority(root)
    if f0 != math.inf:
        fringe.append((f0, tie, root))
    expansions = generated = 0
    push, pop = heapq.heappush, heapq.heappop
    state_key, is_goal, children = space.state_key, space.is_goal, space.children
    while fringe:
        if should_stop is not None and should_stop():
            return SearchResult(None, "stopped", expansions, generated, time.perf_counter() - start)
        _, _, node = pop(fringe)
        if is_goal(node):
            return SearchResult(node, "solved", expansions, generated, time.perf_counter() - start)
        key = state_key(node)
        if key in closed:
            continue
        closed.add(key)
        expansions += 1
        for child in children(node):
            generated += 1
            if state_key(child) in closed:
                continue
            f = priority(child)
            if f == math.inf:
                continue
            tie += 1
            push(fringe, (f, tie, child))
    return SearchResult(None, "exhausted", expansions, generated, time.perf_counter() - start)


def beam_search(
    space: SearchSpace[N],
    priority: Priority,
    width: int,
    *,
    should_stop: Callable[[], bool] | None = None,
) -> SearchResult[N]:
    """Appendix listing "Beam Search" (Beam_W): keep the W best of each layer's children."""
    if width < 1:
        raise ValueError(f"beam width must be at least 1, got {width}")
    start = time.perf_counter()
    closed: set[Hashable] = set()
    tie = 0
    root = space.root()
    fringe: list[tuple[Any, int, N]] = []
    f0 = priority(root)
    if f0 != math.inf:
        fringe.append((f0, tie, root))
    expansions = generated = 0
    state_key, is_goal, children = space.state_key, space.is_goal, space.children
    while fringe:
        beam = heapq.nsmallest(width, fringe)
        fringe = []
        for _, _, node in beam:
            if should_stop is not None and should_stop():
                return SearchResult(
                    None, "stopped", expansions, generated, time.perf_counter() - start
                )
            if is_goal(node):
                return SearchResult(
                    node, "solved", expansions, generated, time.perf_counter() - start
                )
            key = state_key(node)
            if key in closed:
                continue
            expansions += 1
            for child in children(node):
                generated += 1
                f = priority(child)
                if f == math.inf:
                    continue
                tie += 1
                fringe.append((f, tie, child))
            closed.add(key)
    return SearchResult(None, "exhausted", expansions, generated, time.perf_counter() - start)


SEARCH_ROUTINES = {"bfs": best_first_search, "beam": beam_search}
