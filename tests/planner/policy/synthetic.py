"""Hand-built (state, goal) graphs and policy examples for the policy tests (no domain)."""

from __future__ import annotations

import numpy as np

from lazytamp.planner.policy.examples import ActionChoice, PolicyExample
from lazytamp.planner.policy.graph import GraphEncoding, GraphObject, encode_graph

OPERATORS = ("pick", "place", "stack", "unstack")


def scene(rng: np.random.Generator, blocks: int) -> GraphEncoding:
    """A table and ``blocks`` blocks on it at random places, with a random goal tower."""
    objects = [GraphObject("table", "table", (0.0, 0.0, 0.3), (1.0, 1.0, 0.05))]
    for i in range(blocks):
        xy = rng.uniform(-0.4, 0.4, size=2)
        objects.append(
            GraphObject(f"b{i}", "block", (float(xy[0]), float(xy[1]), 0.35), (0.045,) * 3)
        )
    above = {(f"b{i}", "table") for i in range(blocks)}
    order = rng.permutation(blocks)
    goal = {(f"b{order[k]}", f"b{order[k + 1]}") for k in range(min(2, blocks - 1))}
    return encode_graph(objects, above, goal)


def actions_of(graph: GraphEncoding) -> tuple[ActionChoice, ...]:
    """pick(b) for every block and stack(b, c) for every ordered pair of blocks."""
    blocks = [i for i, n in enumerate(graph.names) if n != "table"]
    picks = [ActionChoice("pick", (b,)) for b in blocks]
    stacks = [ActionChoice("stack", (b, c)) for b in blocks for c in blocks if b != c]
    return (*picks, *stacks)


def examples(count: int, seed: int, blocks: tuple[int, int] = (2, 5)) -> list[PolicyExample]:
    """``count`` examples over random scenes; the demonstrated action is a random one."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        graph = scene(rng, int(rng.integers(blocks[0], blocks[1] + 1)))
        actions = actions_of(graph)
        out.append(PolicyExample(graph, actions, int(rng.integers(len(actions)))))
    return out


def permuted(graph: GraphEncoding, order: list[int]) -> GraphEncoding:
    """``graph`` with its objects listed in ``order`` (new node i is old node order[i])."""
    new_of = {old: new for new, old in enumerate(order)}
    edges = np.array([[new_of[int(a)], new_of[int(b)]] for a, b in graph.edges], dtype=np.int64)
    return GraphEncoding(
        tuple(graph.names[i] for i in order),
        graph.nodes[order],
        edges.reshape(-1, 2),
        graph.edge_features.copy(),
    )
