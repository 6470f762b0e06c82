"""A synthetic high-volume LAZY run, as a bottleneck scene without feedback makes one: the
same few skeletons found and refined again and again, each refinement a dozen stream
evaluations (a quarter failing) with a Φ update after each, a node expanded now and then,
solved at the end.  Events as the scheduler decodes them (``Event.to_dict()`` dicts)."""

from __future__ import annotations

import collections
from collections.abc import Iterator
from typing import Any

NODES = 3  # skeleton nodes under the root, re-found in turn
EVALS = 12  # stream evaluations per refinement


def flood_events(
    skeletons: int, dt: float = 1e-4, grow_every: int = 50
) -> Iterator[dict[str, Any]]:
    """The events of ``skeletons`` refinements, ``dt`` seconds apart; a new node is expanded
    every ``grow_every`` skeletons (the tree grows while the budget thins the stream out)."""
    t = 1_000.0
    attempts: collections.Counter[str] = collections.Counter()
    successes: collections.Counter[str] = collections.Counter()

    def at(event: dict[str, Any]) -> dict[str, Any]:
        nonlocal t
        t += dt
        return {**event, "t": t}

    yield at(_node(0, None, 0))
    for node in range(1, NODES + 1):
        yield at(_node(node, 0, 1))
    next_node = NODES + 1
    for sid in range(skeletons):
        if sid and sid % grow_every == 0:
            yield at(_node(next_node, 0, 1))
            next_node += 1
        node = 1 + sid % NODES
        keys = [f"k{node}-{j}" for j in range(3)]
        cg = [{"stream": "s", "inputs": ["?a"], "outputs": ["?x"], "key": k} for k in keys]
        actions = [f"(act{node} a)"]
        yield at(
            {
                "kind": "skeleton_found",
                "skeleton_id": sid,
                "node_id": node,
                "actions": actions,
                "cg": cg,
            }
        )
        yield at({"kind": "refinement_started", "skeleton_id": sid})
        for j in range(EVALS):
            key = keys[j % 3]
            ok = j % 4 != 3
            attempts[key] += 1
            successes[key] += ok
            yield at(
                {
                    "kind": "stream_evaluated",
                    "skeleton_id": sid,
                    "stream": "s",
                    "cg_key": key,
                    "inputs": [[0.5, 1.5, 2.5]],
                    "outputs": [[0.1, 0.2, 0.3]] if ok else None,
                    "error": None,
                }
            )
            yield at(
                {
                    "kind": "feasibility_updated",
                    "cg_key": key,
                    "attempts": attempts[key],
                    "successes": successes[key],
                }
            )
        if sid == skeletons - 1:
            yield at({"kind": "solved", "skeleton_id": sid, "actions": actions})
        else:
            yield at(
                {
                    "kind": "refinement_failed",
                    "skeleton_id": sid,
                    "action_index": 0,
                    "action": actions[0],
                }
            )


def phi_of(events: list[dict[str, Any]]) -> list[tuple[str, int, int]]:
    """The final Φ table of a flood: the last counts of each key."""
    last = {}
    for e in events:
        if e["kind"] == "feasibility_updated":
            last[e["cg_key"]] = (e["cg_key"], e["attempts"], e["successes"])
    return sorted(last.values())


def _node(node: int, parent: int | None, depth: int) -> dict[str, Any]:
    return {
        "kind": "node_expanded",
        "node_id": node,
        "parent_id": parent,
        "action": None if parent is None else f"(act{node} a)",
        "depth": depth,
        "priority": float(depth),
        "children": NODES if parent is None else 0,
    }
