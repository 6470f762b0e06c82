"""Best-first search, exactly as the paper's appendix listing "Best-first search".

The goal test and the closed test happen when a node is *popped*, and a state enters
``closed`` once its node has been expanded.  A child whose state is already closed is not
pushed: the listing would push it and skip it on popping, so the returned node is the same
and the priority is not computed in vain.  Ties in priority are broken by ``tie_break``
(lower first) where one is given, then first-in first-out.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Hashable
from typing import Any

from lazytamp.planner.search.space import N, Priority, SearchResult, SearchSpace


def best_first_search(
    space: SearchSpace[N],
    priority: Priority,
    *,
    should_stop: Callable[[], bool] | None = None,
    tie_break: Priority | None = None,
) -> SearchResult[N]:
    """Appendix listing "Best-first search": pop argmin f, goal test, closed test, expand;
    nodes of equal f in order of ``tie_break`` (None: first-in first-out)."""
    start = time.perf_counter()
    closed: set[Hashable] = set()
    root = space.root()
    fringe: list[tuple[Any, float, int, N]] = []
    tie = 0
    f0 = priority(root)
    if f0 != math.inf:
        fringe.append((f0, 0.0 if tie_break is None else tie_break(root), tie, root))
    expansions = generated = 0
    push, pop = heapq.heappush, heapq.heappop
    state_key, is_goal, children = space.state_key, space.is_goal, space.children
    while fringe:
        if should_stop is not None and should_stop():
            return SearchResult(None, "stopped", expansions, generated, time.perf_counter() - start)
        node = pop(fringe)[3]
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
            push(fringe, (f, 0.0 if tie_break is None else tie_break(child), tie, child))
    return SearchResult(None, "exhausted", expansions, generated, time.perf_counter() - start)
