"""Behaviour-cloning examples for the skeleton-search policy (paper, Section "Architecture and
Training of the Skeleton Search Policy", "Training"): (goal, state, action) tuples taken along
the solutions LAZY(h_add) found.

A ``PolicyExample`` is one expanded search node: the (state, goal) graph, the node's applicable
actions (one per child, in the children's order) and which of them the demonstration took.  An
action is its operator's name and the graph nodes of its object arguments (arguments that are no
node of the graph, such as sampled poses and confs, are left out), which is what the policy's
action encoder reads.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from lazytamp.planner.policy.graph import GraphEncoding


@dataclass(frozen=True)
class ActionChoice:
    """One applicable action as the policy sees it: the operator and the graph-node indices of
    its object arguments, in argument order."""

    operator: str
    arguments: tuple[int, ...]


@dataclass(frozen=True)
class PolicyExample:
    """One (goal, state, action) tuple: ``graph`` encodes the state and the goal, ``actions``
    are the state's applicable actions, ``target`` indexes the demonstrated one."""

    graph: GraphEncoding
    actions: tuple[ActionChoice, ...]
    target: int

    def __post_init__(self) -> None:
        if not 0 <= self.target < len(self.actions):
            raise ValueError(f"target {self.target} is not one of {len(self.actions)} actions")


def action_choice(graph: GraphEncoding, operator: str, args: Sequence[str]) -> ActionChoice:
    """The ``ActionChoice`` of a ground action ``operator(args)`` in ``graph``: the arguments
    that name graph nodes, by index."""
    return action_choices(graph, [(operator, args)])[0]


def action_choices(
    graph: GraphEncoding, actions: Iterable[tuple[str, Sequence[str]]]
) -> list[ActionChoice]:
    """``action_choice`` of each ``(operator, args)`` in ``graph`` (the name index built once)."""
    index = {name: i for i, name in enumerate(graph.names)}
    return [ActionChoice(op, tuple(index[a] for a in args if a in index)) for op, args in actions]
