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
from typing import Any

NodePriority = Callable[[Any], Any]
PriorityFactory = Callable[..., NodePriority]
PRIORITIES: dict[str, PriorityFactory] = {}


def register_priority(name: str) -> Callable[[PriorityFactory], PriorityFactory]:
    """Register a priority factory ``factory(h, *, weight=...) -> f`` under ``name``."""

    def deco(factory: PriorityFactory) -> PriorityFactory:
        PRIORITIES[name] = factory
        return factory

    return deco


@register_priority("astar")
def astar_priority(h: Callable[[Any], float], **_: Any) -> NodePriority:
    """A*: f(n) = g(n) + h(n)."""

    def f(node: Any) -> Any:
        hv = h(node)
        if hv == math.inf:
            return math.inf
        return (node.g + hv, hv)

    return f


@register_priority("gbfs")
def greedy_priority(h: Callable[[Any], float], **_: Any) -> NodePriority:
    """Greedy best-first: f(n) = h(n), ties broken by g(n)."""

    def f(node: Any) -> Any:
        hv = h(node)
        if hv == math.inf:
            return math.inf
        return (hv, node.g)

    return f


@register_priority("wastar")
def weighted_priority(h: Callable[[Any], float], *, weight: float = 2.0, **_: Any) -> NodePriority:
    """Weighted A*: f(n) = g(n) + w h(n)."""

    def f(node: Any) -> Any:
        hv = h(node)
        if hv == math.inf:
            return math.inf
        return (node.g + weight * hv, hv)

    return f


PRIORITIES["greedy"] = greedy_priority
PRIORITIES["weighted"] = weighted_priority


def make_priority(name: str, h: Callable[[Any], float], *, weight: float = 2.0) -> NodePriority:
    """The generic priority registered under ``name`` (astar, gbfs/greedy, wastar/weighted)."""
    factory = PRIORITIES.get(name)
    if factory is None:
        raise ValueError(f"unknown priority {name!r}; choose one of {', '.join(PRIORITIES)}")
    return factory(h, weight=weight)
