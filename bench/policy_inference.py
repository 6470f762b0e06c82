"""Benchmark: the learned policy's cost per expansion, beside h_add's, in the same run.

LevinTS with the "gat" policy calls ``GATPolicy.probabilities(node, children)`` once per
expanded node: encode the node's state as a graph (the domain's encode hook), build an
``ActionChoice`` per child, one forward pass of the network over all the children.  This times
those parts (encode, collate, forward, and the whole call) with torch on one thread, on nodes of
a rearrangement problem of about 20 objects (the first Clutter test problem with at least
``--objects`` objects), and beside them what A* computes at the same expansion: h_add of every
child (the space's heuristic, first evaluation of each state).  The network is freshly
initialised (or ``--model``): its weights do not change its cost.

    .venv/bin/python bench/policy_inference.py [--objects 20] [--nodes 30] [--repeat 20] [--json OUT]

Each node's figures are the median and the fastest of ``--repeat`` calls (on a shared machine
the median includes time the process was descheduled); the report gives the median and the 90th
percentile of each over the nodes, and the ratio policy / h_add per expansion.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]


def _problem(min_objects: int, seed: int) -> tuple[Any, int, str]:
    from lazytamp.domains.registry import get_domain

    plugin = get_domain("rearrangement")
    for k in range(50):
        doc = plugin.generate("clutter", "test", 1, seed + k)[0]
        checked = plugin.check(doc)
        objects = len(checked.scene.tables) + len(checked.scene.blocks)
        if objects >= min_objects:
            problem = plugin.build(checked)
            problem.encoder = plugin.encoder(checked)
            return problem, objects, doc.name
    raise SystemExit(f"no clutter test problem with {min_objects} objects in 50 seeds")


def _nodes(space: Any, count: int) -> list[tuple[Any, list[Any]]]:
    """The first ``count`` nodes with children in breadth-first order, with their children."""
    out, frontier = [], [space.root()]
    while frontier and len(out) < count:
        node = frontier.pop(0)
        children = list(space.children(node))
        if children:
            out.append((node, children))
            frontier.extend(children)
    return out


def _median_ms(fn: Any, repeat: int, fastest: dict[str, float], key: str) -> float:
    """The median of ``repeat`` calls of ``fn`` in ms; the fastest call goes to ``fastest``."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    fastest[key.replace("_ms", "_fastest_ms")] = 1e3 * min(times)
    return 1e3 * statistics.median(times)


def _summary(values: list[float]) -> dict[str, float]:
    ordered = sorted(values)
    return {
        "median": round(statistics.median(ordered), 4),
        "p90": round(ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))], 4),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=20)
    parser.add_argument("--nodes", type=int, default=30)
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--model", default=None, help="a checkpoint (default: fresh weights)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)

    import torch

    from lazytamp.planner.lazy.skeleton import SkeletonSpace
    from lazytamp.planner.policy.checkpoint import load_model
    from lazytamp.planner.policy.examples import action_choice
    from lazytamp.planner.policy.learned import GATPolicy
    from lazytamp.planner.policy.model import PolicyNetwork, collate

    torch.set_num_threads(1)
    problem, objects, name = _problem(args.objects, args.seed)
    if args.model:
        model = load_model(args.model)[0]
    else:
        torch.manual_seed(0)
        model = PolicyNetwork(sorted(a.name for a in problem.domain.actions)).eval()
    policy = GATPolicy(problem.encoder, model)
    nodes = _nodes(SkeletonSpace(problem, heuristic="zero"), args.nodes)
    for node, children in nodes[:3]:  # warm-up
        policy.probabilities(node, children)

    rows = []
    for node, children in nodes:
        graph = problem.encoder(node.state)
        actions = [action_choice(graph, c.action.name, c.action.args) for c in children]
        batch = collate([(graph, actions)], model.operators, model.shape.max_arity)

        def forward(batch: Any = batch) -> None:
            with torch.inference_mode():
                model(batch)

        row: dict[str, float] = {"children": len(children)}
        timed = {
            "encode_ms": lambda n=node: problem.encoder(n.state),
            "collate_ms": lambda g=graph, a=actions: collate(
                [(g, a)], model.operators, model.shape.max_arity
            ),
            "forward_ms": forward,
            "policy_ms": lambda n=node, c=children: policy.probabilities(n, c),
        }
        for key, fn in timed.items():
            row[key] = _median_ms(fn, args.repeat, row, key)
        rows.append(row)
    # the baseline: h_add of every child at the same expansions, in a fresh space (first
    # evaluation of each state; h is memoised per state after that)
    space = SkeletonSpace(problem)
    space.heuristic(space.root())  # builds h_add's tables (once per problem)
    for row, (_, children) in zip(rows, _nodes(space, args.nodes), strict=True):
        assert len(children) == row["children"]  # the same nodes, in the same order
        t = time.perf_counter()
        for child in children:
            space.heuristic(child)
        row["hadd_ms"] = 1e3 * (time.perf_counter() - t)

    report: dict[str, Any] = {
        "problem": name,
        "objects": objects,
        "nodes": len(rows),
        "torch_threads": torch.get_num_threads(),
        "children": _summary([float(r["children"]) for r in rows]),
    }
    keys = ("encode", "collate", "forward", "policy")
    for key in [*(f"{k}_ms" for k in keys), *(f"{k}_fastest_ms" for k in keys), "hadd_ms"]:
        report[key] = _summary([r[key] for r in rows if key in r])
    ratios = [r["policy_ms"] / r["hadd_ms"] for r in rows if r.get("hadd_ms")]
    report["policy_over_hadd"] = _summary(ratios) if ratios else None
    print(json.dumps(report, indent=2))
    if args.json:
        args.json.write_text(json.dumps({"summary": report, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
