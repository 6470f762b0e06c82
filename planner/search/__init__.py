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

from collections.abc import Callable
from typing import Protocol

from lazytamp.planner.registry import Registry
from lazytamp.planner.search.beam import beam_search, widening_beam_search
from lazytamp.planner.search.best_first import best_first_search
from lazytamp.planner.search.space import N, Priority, SearchResult, SearchSpace, SearchStatus


class SearchRoutine(Protocol):
    """A search routine chosen by name: every routine takes the beam width (best-first
    search ignores it)."""

    def __call__(
        self,
        space: SearchSpace[N],
        priority: Priority,
        *,
        beam_width: int = 1,
        should_stop: Callable[[], bool] | None = None,
    ) -> SearchResult[N]: ...


SEARCH_ROUTINES: Registry[SearchRoutine] = Registry("search routine")


@SEARCH_ROUTINES.register("bfs")
def run_best_first(
    space: SearchSpace[N],
    priority: Priority,
    *,
    beam_width: int = 1,
    should_stop: Callable[[], bool] | None = None,
) -> SearchResult[N]:
    """``best_first_search`` (the beam width is not used)."""
    return best_first_search(space, priority, should_stop=should_stop)


@SEARCH_ROUTINES.register("beam")
def run_beam(
    space: SearchSpace[N],
    priority: Priority,
    *,
    beam_width: int = 1,
    should_stop: Callable[[], bool] | None = None,
) -> SearchResult[N]:
    """``beam_search`` with width ``beam_width``."""
    return beam_search(space, priority, beam_width, should_stop=should_stop)


__all__ = [
    "SEARCH_ROUTINES",
    "Priority",
    "SearchRoutine",
    "SearchResult",
    "SearchSpace",
    "SearchStatus",
    "beam_search",
    "best_first_search",
    "widening_beam_search",
]
