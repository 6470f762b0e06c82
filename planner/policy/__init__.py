"""The skeleton-search policy π(a|s, G) (paper, Section "Skeleton Search Routines and their
Priority Functions", Eq. levin, and Section "Architecture and Training of the Skeleton Search
Policy").

A policy maps a search node (its logical state and partial skeleton, the goal being the
problem's) and the node's children (one per applicable ground action) to a probability
distribution over those children.  LevinTS (planner.priority) multiplies these by φ and
renormalises (Section "Feedback in LevinTS Priority").  ``UniformPolicy`` is the
uninformed policy; the learned GAT policy is a later addition registered here by name.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Policy(Protocol):
    def probabilities(self, node: Any, children: Sequence[Any]) -> Sequence[float]:
        """π(a|s, G) for each child of ``node`` (same order); non-negative, summing to 1."""
        ...


class UniformPolicy:
    """π(a|s, G) = 1 / |children|."""

    name = "uniform"

    def probabilities(self, node: Any, children: Sequence[Any]) -> list[float]:
        n = len(children)
        return [1.0 / n] * n if n else []


POLICIES: dict[str, type] = {"uniform": UniformPolicy}


def get_policy(name: str | None, problem: Any = None) -> Policy:
    """The policy registered under ``name`` (``None`` means uniform)."""
    if name is None or name == "uniform":
        return UniformPolicy()
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; installed: {', '.join(sorted(POLICIES))}")
    return POLICIES[name]()
