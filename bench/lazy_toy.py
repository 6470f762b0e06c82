"""Benchmark: LAZY on 50 seeded 2-D pick-and-place problems of growing size.

Four configurations, in one run, on the same problems and seeds:

* ``astar_hadd_feedback``: LAZY(A*, h_add) with feedback (c = 1/φ in g and in h's relaxed
  operators, the default ``heuristic_costs="feedback"``), the baseline;
* ``astar_hadd_feedback_unit_h``: the same with the paper's rule, c = 1/φ in g only
  (``heuristic_costs="unit"``);
* ``astar_hadd_nofeedback``: the same with Φ kept out of the priority (unit costs);
* ``bfs_levints_uniform``: LAZY(BFS) with the LevinTS priority and the uniform policy
  (π̄ ∝ π φ, with feedback).

Per configuration: problems solved within the time limit, median wall time (over solved
problems, and over all problems counting an unsolved one as the limit), median expansions,
median stream evaluations, and ratios to the baseline.  Every solution is replayed through
the domain's geometric checks; a plan that fails them counts as unsolved.

    .venv/bin/python bench/lazy_toy.py --json bench/lazy_toy.json
    .venv/bin/python bench/lazy_toy.py --profile bench/lazy_toy_profile.txt   # one run, pyinstrument
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from lazytamp.domains.pickplace2d import generator
from lazytamp.domains.registry import get_domain
from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.structs import LazyConfig

CONFIGS = {
    "astar_hadd_feedback": LazyConfig(search="bfs", priority="astar", heuristic="hadd"),
    "astar_hadd_feedback_unit_h": LazyConfig(
        search="bfs", priority="astar", heuristic="hadd", heuristic_costs="unit"
    ),
    "astar_hadd_nofeedback": LazyConfig(
        search="bfs", priority="astar", heuristic="hadd", feedback=False
    ),
    "bfs_levints_uniform": LazyConfig(search="bfs", priority="levints", policy=None),
}
BASELINE = "astar_hadd_feedback"


def problems(count: int, seed: int, max_blocks: int):
    return generator.generate("growing", "test", count, seed, max_blocks=max_blocks)


def run_one(plugin, doc, config: LazyConfig, time_limit: float, seed: int) -> dict:
    t0 = time.perf_counter()
    checked = plugin.check(doc)
    problem = plugin.build(checked, seed=seed)
    res = lazy(problem, config, time_limit=time_limit, seed=seed)
    wall = time.perf_counter() - t0
    violations = plugin.violations(checked, res) if res.solved else []
    return {
        "problem": doc.name,
        "blocks": len(doc.scene["blocks"]),
        "status": res.status if not violations else "invalid_plan",
        "solved": res.solved and not violations,
        "seconds": wall,
        "expansions": res.stats.expansions,
        "skeletons": res.stats.skeletons,
        "stream_evaluations": res.stats.stream_evaluations,
        "search_seconds": res.stats.search_seconds,
        "refine_seconds": res.stats.refine_seconds,
        "plan_length": len(res.plan) if res.plan else None,
        "violations": violations,
    }


def summarise(rows: list[dict], time_limit: float) -> dict:
    solved = [r for r in rows if r["solved"]]

    def med(key: str, subset: list[dict]) -> float | None:
        return statistics.median(r[key] for r in subset) if subset else None

    return {
        "solved": len(solved),
        "total": len(rows),
        "solve_rate": len(solved) / len(rows) if rows else 0.0,
        "median_s": med("seconds", solved),
        "median_s_all": statistics.median(
            r["seconds"] if r["solved"] else time_limit for r in rows
        ),
        "median_expansions": med("expansions", rows),
        "median_stream_evaluations": med("stream_evaluations", rows),
        "median_skeletons": med("skeletons", rows),
        "search_seconds": sum(r["search_seconds"] for r in rows),
        "refine_seconds": sum(r["refine_seconds"] for r in rows),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=50)
    ap.add_argument("--max-blocks", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--json", default=None, metavar="PATH")
    ap.add_argument(
        "--profile", default=None, metavar="PATH", help="profile one run with pyinstrument"
    )
    args = ap.parse_args(argv)
    plugin = get_domain("pickplace2d")
    docs = problems(args.count, args.seed, args.max_blocks)

    if args.profile:
        from pyinstrument import Profiler

        doc = docs[-1]
        profiler = Profiler(interval=0.0005)
        profiler.start()
        row = run_one(plugin, doc, CONFIGS[BASELINE], args.time_limit, args.seed)
        profiler.stop()
        text = profiler.output_text(unicode=False, color=False, show_all=False)
        Path(args.profile).write_text(text)
        print(json.dumps(row, indent=1))
        print(text[:6000])
        return 0

    from tqdm import tqdm

    rows: dict[str, list[dict]] = {name: [] for name in args.configs}
    with tqdm(total=len(docs) * len(args.configs), desc="lazy_toy", unit="run") as bar:
        for doc in docs:
            for name in args.configs:
                rows[name].append(run_one(plugin, doc, CONFIGS[name], args.time_limit, args.seed))
                bar.set_postfix_str(f"{name[:14]} {doc.name.rsplit('-', 1)[-1]}")
                bar.update()
    summary = {name: summarise(r, args.time_limit) for name, r in rows.items()}
    base = summary.get(BASELINE)
    for name, s in summary.items():
        if base is not None and name != BASELINE:
            s["solve_rate_ratio_to_baseline"] = (
                s["solve_rate"] / base["solve_rate"] if base["solve_rate"] else None
            )
            s["median_s_all_ratio_to_baseline"] = (
                s["median_s_all"] / base["median_s_all"] if base["median_s_all"] else None
            )
    print(
        f"{'config':24} {'solved':>8} {'median_s':>9} {'med_s_all':>9} {'med_exp':>8} "
        f"{'med_evals':>9} {'med_skel':>8}"
    )
    for name, s in summary.items():
        ms = f"{s['median_s']:.3f}" if s["median_s"] is not None else "-"
        print(
            f"{name:24} {s['solved']:>3}/{s['total']:<4} {ms:>9} {s['median_s_all']:>9.3f} "
            f"{s['median_expansions']:>8} {s['median_stream_evaluations']:>9} "
            f"{s['median_skeletons']:>8}"
        )
    if args.json:
        out = {
            "benchmark": "lazy_toy",
            "domain": "pickplace2d",
            "family": "growing",
            "count": args.count,
            "max_blocks": args.max_blocks,
            "seed": args.seed,
            "time_limit": args.time_limit,
            "baseline": BASELINE,
            "configs": summary,
            "runs": rows,
        }
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
