"""Generic priorities for the search routines on nodes with a cost-to-come ``g`` and a
heuristic h, chosen by name (the classical planner's; LAZY's own priorities, with feedback,
are in ``lazytamp.planner.lazy.priority``).

A* f = g + h (ties: smaller h first), greedy f = h (ties: smaller g first), weighted A*
f = g + w h (ties: smaller h).  Each returns ``math.inf`` when h is infinite so that the
search routines prune the node (paper, appendix listing "Best-first search").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

from lazytamp.planner.registry import Registry

NodePriority = Callable[[Any], Any]  # a node (with its cost-to-come ``g``) -> f, lower first
NodeHeuristic = Callable[[Any], float]


class PriorityFactory(Protocol):
    """``factory(h, weight=w)``: the priority f on nodes built on the heuristic h."""

    def __call__(self, h: NodeHeuristic, *, weight: float = 2.0) -> NodePriority: ...


PRIORITIES: Registry[PriorityFactory] = Registry("priority")


@PRIORITIES.register("astar")
def astar_priority(h: NodeHeuristic, **_: Any) -> NodePriority:
    """A*: f(n) = g(n) + h(n)."""

    def f(node: Any) -> Any:
        hv = h(node)
        if hv == math.inf:
            return math.inf
        return (node.g + hv, hv)

    return f


@PRIORITIES.register("gbfs", "greedy")
def greedy_priority(h: NodeHeuristic, **_: Any) -> NodePriority:
    """Greedy best-first: f(n) = h(n), ties broken by g(n)."""

    def f(node: Any) -> Any:
        hv = h(node)
        if hv == math.inf:
            return math.inf
        return (hv, node.g)

    return f


@PRIORITIES.register("wastar", "weighted")
def weighted_priority(h: NodeHeuristic, *, weight: float = 2.0, **_: Any) -> NodePriority:
    """Weighted A*: f(n) = g(n) + w h(n)."""

    def f(node: Any) -> Any:
        hv = h(node)
        if hv == math.inf:
            return math.inf
        return (node.g + weight * hv, hv)

    return f


def make_priority(name: str, h: NodeHeuristic, *, weight: float = 2.0) -> NodePriority:
    """The generic priority registered under ``name`` (astar, gbfs/greedy, wastar/weighted)."""
    return PRIORITIES.get(name)(h, weight=weight)
