"""What a search routine runs over and returns: the appendix's search space (n0, C(n), T(n), G)
and the result of a search (paper, appendix listings "Best-first search" and "Beam Search")."""

from __future__ import annotations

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
    # Beam_W: the search dropped an open node for want of a place in the beam (so "exhausted"
    # does not mean that no goal is reachable); best-first search never does
    pruned: bool = False
