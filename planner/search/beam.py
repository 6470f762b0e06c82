"""Beam_W, the paper's appendix listing "Beam Search", with one change.

The listing fills the beam Q_W with the W best nodes of the fringe and then skips those whose
state is closed, so a closed child takes a beam place it can never use: under Beam_1 a node
whose best child returns to an expanded state (in a rearrangement, picking a block placed
back is the state of the first pick: a held block's pose is no fluent) ends the pass, although
its other children are open.  Here the beam is filled with the W best nodes whose state is not
closed (a goal node always qualifies, as the listing tests the goal first), so a pass ends
only when every child of the beam is closed or a dead end.  Where no beam place goes to a
closed state, the search is the listing's.  Its ``Q_W := Q ∪ {n}`` is read as the evident
``Q_W := Q_W ∪ {n}``.  Ties in priority are broken first-in first-out.

``widening_beam_search`` (an extension of the paper, LAZY's default for Beam_W) runs a pass of
Beam_W and, when it ends without a goal after dropping open nodes, the passes of Beam_2W,
Beam_4W, ... from the root, until one finds a goal or drops nothing (then no goal is reachable
over open states: that pass was a breadth-first search).  A Beam_1 pass that a learned policy
leads into a corner (every child of its node a dead end or an expanded state) then no longer
ends the run with time left; LAZY's tree persists, so the wider passes expand only new nodes.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Hashable
from typing import Any

from lazytamp.planner.search.space import N, Priority, SearchResult, SearchSpace


def beam_search(
    space: SearchSpace[N],
    priority: Priority,
    width: int,
    *,
    should_stop: Callable[[], bool] | None = None,
) -> SearchResult[N]:
    """Appendix listing "Beam Search" (Beam_W): keep the W best open children of each layer."""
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
    pruned = False
    state_key, is_goal, children = space.state_key, space.is_goal, space.children
    while fringe:
        heapq.heapify(fringe)
        beam: list[tuple[Any, int, N]] = []
        while fringe and len(beam) < width:
            entry = heapq.heappop(fringe)
            node = entry[2]
            if state_key(node) not in closed or is_goal(node):
                beam.append(entry)
        if not pruned and fringe:  # did an open state have no place in the beam?
            kept = {state_key(e[2]) for e in beam}
            pruned = any((k := state_key(e[2])) not in closed and k not in kept for e in fringe)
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
    return SearchResult(
        None, "exhausted", expansions, generated, time.perf_counter() - start, pruned
    )


def widening_beam_search(
    space: SearchSpace[N],
    priority: Priority,
    width: int,
    *,
    should_stop: Callable[[], bool] | None = None,
) -> SearchResult[N]:
    """Beam_W, then Beam_2W, Beam_4W, ... while a pass ends without a goal having dropped open
    nodes (module docstring); the last pass's result with the counts and time of all passes
    together (a width below 1 is refused by the first pass, ``beam_search``)."""
    start = time.perf_counter()
    expansions = generated = 0
    while True:
        res = beam_search(space, priority, width, should_stop=should_stop)
        expansions += res.expansions
        generated += res.generated
        if res.status != "exhausted" or not res.pruned:
            res.expansions, res.generated = expansions, generated
            res.seconds = time.perf_counter() - start
            return res
        width *= 2
