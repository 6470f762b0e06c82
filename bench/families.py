"""Benchmark: LAZY(A*, h_add) on the five rearrangement families (paper Sec. VI, Table I).

For each family the first ``--count`` test problems (generator seed ``--seed``, default 0 and 20)
are solved by ``lazy(problem, LazyConfig(search="bfs", priority="astar", heuristic=H,
heuristic_costs=C))`` for each A* variant "H/C", H of ``--heuristics`` (default h_add only) and
C of ``--heuristic-costs`` (default both), run interleaved problem by problem so that all see
the same machine load: "unit" is the paper's rule (the feedback costs 1/φ in g only, h on unit
costs), "feedback" also charges them in h's relaxed operators
(``lazytamp.planner.lazy.optimistic.FeedbackCostHeuristic``).  Each problem gets
``--time-limit`` seconds (default 90), ``--workers`` problems at a time (default 2, one process
per problem so pybullet worlds never share a process), and every solution is replayed by the
independent validator (``lazytamp.domains.rearrangement.validator.validate``).  Planning time is the wall
time of the ``lazy`` call (including the search space's set-up); a problem that is not solved
within the limit (or whose worker overruns it by more than ``--grace`` seconds and is killed)
counts as unsolved.

Prints, per family: percent solved next to the paper's LAZY(h_add) row, median / p90 planning
time over the solved problems, median stream evaluations and skeletons, and the share of
solutions the validator accepts.  ``--json PATH`` writes
``{"families": {F: {"solved", "total", "median_s", "p90_s", "validated", ...}}, "variants":
{C: {F: ...}}, ...}`` ("families" holds the first variant given).

    .venv/bin/python bench/families.py --count 5 --time-limit 30 --json /tmp/families.json
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import queue
import statistics
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]

PAPER_LAZY_HADD = {
    "random": 91.8,
    "clutter": 61.0,
    "stacking": 88.0,
    "sorting": 68.0,
    "distractors": 99.8,
}
FAMILY_ORDER = ("random", "clutter", "stacking", "sorting", "distractors")


def solve_one(
    doc_json: dict[str, Any], time_limit: float, seed: int, variant: str, out: Any
) -> None:
    """Worker process: build, plan, validate one problem; put a result dict on ``out``."""
    from lazytamp.domains.rearrangement.plan_format import load_plan
    from lazytamp.domains.rearrangement.plugin import PLUGIN
    from lazytamp.domains.rearrangement.validator import validate
    from lazytamp.domains.registry import ProblemDocument
    from lazytamp.planner.lazy.algorithm import lazy
    from lazytamp.planner.structs import LazyConfig

    doc = ProblemDocument.model_validate(doc_json)
    res: dict[str, Any] = {"name": doc.name, "family": doc.family, "variant": variant}
    heuristic, costs = variant.split("/")
    try:
        checked = PLUGIN.check(doc)
        problem, streams = PLUGIN.build_streams(checked, seed=seed)
        config = LazyConfig(
            search="bfs",
            priority="astar",
            heuristic=heuristic,
            heuristic_costs=costs,
        )
        t = time.perf_counter()
        result = lazy(problem, config, time_limit=time_limit, seed=seed)
        elapsed = time.perf_counter() - t
        counts = dict(streams.counts)
        counts["collision_checks"] = streams.checker.checks
        res.update(
            status=result.status,
            message=result.message,
            seconds=elapsed,
            solved=result.solved and elapsed <= time_limit,
            stream_evaluations=result.stats.stream_evaluations,
            skeletons=result.stats.skeletons,
            expansions=result.stats.expansions,
            search_seconds=result.stats.search_seconds,
            refine_seconds=result.stats.refine_seconds,
            counts=counts,
            valid=None,
        )
        if result.solved:
            plan = load_plan(PLUGIN.solution_to_json(checked, result))
            verdict = validate(checked, plan)
            res["valid"] = verdict.valid
            res["violation"] = verdict.violation
            res["actions"] = len(plan.actions)
    except Exception as exc:  # noqa: BLE001 - a crash is a result to report, not to hide
        res.update(status="error", solved=False, message=f"{type(exc).__name__}: {exc}")
    out.put(res)


def run_all(
    jobs: list[tuple[dict[str, Any], str]],
    time_limit: float,
    workers: int,
    grace: float,
    seed: int,
) -> list[dict[str, Any]]:
    """Solve every (problem document, variant "H/C") job, ``workers`` at a time."""
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    pending = list(enumerate(jobs))
    running: dict[int, tuple[Any, float, dict[str, Any]]] = {}
    results: dict[int, dict[str, Any]] = {}
    bar = tqdm(total=len(jobs), desc="problems", unit="pb")
    by_name: dict[tuple[str, str], int] = {}
    while pending or running:
        while pending and len(running) < workers:
            i, (d, variant) = pending.pop(0)
            proc = ctx.Process(
                target=solve_one, args=(d, time_limit, seed, variant, out), daemon=True
            )
            proc.start()
            running[i] = (proc, time.perf_counter(), (d, variant))
            by_name[d["name"], variant] = i
        try:
            res = out.get(timeout=0.5)
            i = by_name[res["name"], res["variant"]]
            results[i] = res
            proc, _, _ = running.pop(i)
            proc.join(timeout=10)
            bar.update(1)
            bar.set_postfix_str(f"{res['name']}: {res.get('status')}")
        except queue.Empty:
            pass
        now = time.perf_counter()
        for i, (proc, started, (d, variant)) in list(running.items()):
            if i in results:
                continue
            if not proc.is_alive() or now - started > time_limit + grace:
                if proc.is_alive():
                    proc.kill()
                proc.join(timeout=10)
                try:  # it may have reported just before dying
                    while True:
                        res = out.get_nowait()
                        results[by_name[res["name"], res["variant"]]] = res
                except queue.Empty:
                    pass
                if i not in results:
                    results[i] = {
                        "name": d["name"],
                        "family": d.get("family"),
                        "variant": variant,
                        "status": "killed" if now - started > time_limit + grace else "crashed",
                        "solved": False,
                        "seconds": now - started,
                    }
                running.pop(i)
                bar.update(1)
    bar.close()
    return [results[i] for i in range(len(jobs))]


def percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    v = sorted(values)
    k = (len(v) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def summarise(results: list[dict[str, Any]], families: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in families:
        rs = [r for r in results if r.get("family") == f]
        solved = [r for r in rs if r.get("solved")]
        times = [r["seconds"] for r in solved]
        out[f] = {
            "solved": len(solved),
            "total": len(rs),
            "median_s": statistics.median(times) if times else None,
            "p90_s": percentile(times, 0.9),
            "validated": sum(1 for r in solved if r.get("valid")),
            "percent_solved": 100.0 * len(solved) / len(rs) if rs else None,
            "median_stream_evaluations": statistics.median(
                [r["stream_evaluations"] for r in rs if "stream_evaluations" in r]
            )
            if any("stream_evaluations" in r for r in rs)
            else None,
            "median_skeletons": statistics.median([r["skeletons"] for r in rs if "skeletons" in r])
            if any("skeletons" in r for r in rs)
            else None,
            "paper_lazy_hadd": PAPER_LAZY_HADD[f],
            "failures": {
                r["name"]: f"{r.get('status')}: {r.get('message', '')}"[:200]
                for r in rs
                if not r.get("solved")
            },
            "invalid": {r["name"]: r.get("violation") for r in solved if not r.get("valid")},
        }
    return out


def fmt(x: float | None, spec: str = ".1f") -> str:
    return "-" if x is None else format(x, spec)


HEURISTIC_LABEL = {"hadd": "h_add", "hff": "h_ff", "hmax": "h_max"}
COSTS_LABEL = {"unit": "h unit costs", "feedback": "h feedback costs"}


def variant_label(variant: str) -> str:
    """'hadd/feedback' -> 'LAZY(A*, h_add), h feedback costs'."""
    heuristic, costs = variant.split("/")
    return f"LAZY(A*, {HEURISTIC_LABEL[heuristic]}), {COSTS_LABEL[costs]}"


def print_table(variants: dict[str, dict[str, Any]], count: int, time_limit: float) -> None:
    fams = list(next(iter(variants.values())))
    head = f"{'method':<34}" + "".join(f"{f.capitalize():>12}" for f in fams)
    print()
    print(f"percent solved (first {count} test problems per family, {time_limit:g} s limit)")
    print(head)
    print("-" * len(head))
    print(
        f"{'LAZY(h_add), paper (100 pb, 90 s)':<34}"
        + "".join(f"{PAPER_LAZY_HADD[f]:>12.1f}" for f in fams)
    )
    for variant, summary in variants.items():
        print(
            f"{variant_label(variant):<34}"
            + "".join(f"{fmt(summary[f]['percent_solved']):>12}" for f in fams)
        )
        print(
            f"{'  ratio to paper':<34}"
            + "".join(
                f"{fmt(summary[f]['percent_solved'] / PAPER_LAZY_HADD[f] if summary[f]['percent_solved'] is not None else None, '.2f'):>12}"
                for f in fams
            )
        )
    for variant, summary in variants.items():
        print()
        print(variant_label(variant))
        print(
            f"{'family':<12}{'solved':>9}{'median s':>10}{'p90 s':>8}{'evals':>8}{'skel':>6}{'valid':>9}"
        )
        for f in fams:
            s = summary[f]
            print(
                f"{f:<12}{s['solved']:>4}/{s['total']:<4}{fmt(s['median_s'], '.2f'):>10}{fmt(s['p90_s'], '.2f'):>8}"
                f"{fmt(s['median_stream_evaluations'], '.0f'):>8}{fmt(s['median_skeletons'], '.0f'):>6}"
                f"{s['validated']:>5}/{s['solved']:<3}"
            )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=20, help="test problems per family (default 20)")
    ap.add_argument(
        "--time-limit", type=float, default=90.0, help="seconds per problem (default 90)"
    )
    ap.add_argument("--workers", type=int, default=2, help="problems solved at a time (default 2)")
    ap.add_argument(
        "--seed", type=int, default=0, help="generator seed of the first problem (default 0)"
    )
    ap.add_argument(
        "--grace", type=float, default=30.0, help="seconds past the limit before a worker is killed"
    )
    ap.add_argument("--families", nargs="+", default=list(FAMILY_ORDER), choices=FAMILY_ORDER)
    ap.add_argument(
        "--heuristic-costs",
        nargs="+",
        default=["feedback", "unit"],
        choices=list(COSTS_LABEL),
        help="h's operator costs of the A* variants (default both): feedback costs in h's relaxed "
        "operators too, or in g only (unit: the paper's)",
    )
    ap.add_argument(
        "--heuristics",
        nargs="+",
        default=["hadd"],
        choices=list(HEURISTIC_LABEL),
        help="h of the A* variants (default hadd), each with every --heuristic-costs; the "
        "variants run interleaved problem by problem and the first fills 'families'",
    )
    ap.add_argument("--json", type=Path, default=None, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    if args.count < 1 or args.time_limit <= 0 or args.workers < 1:
        ap.error("--count and --workers must be >= 1 and --time-limit > 0")

    from lazytamp.domains.rearrangement.plugin import PLUGIN

    variants = [
        f"{h}/{c}"
        for h in dict.fromkeys(args.heuristics)
        for c in dict.fromkeys(args.heuristic_costs)
    ]
    jobs: list[tuple[dict[str, Any], str]] = []
    for f in args.families:
        for d in PLUGIN.generate(f, "test", args.count, args.seed):
            doc = d.model_dump(mode="json")
            jobs.extend((doc, v) for v in variants)
    t = time.perf_counter()
    results = run_all(jobs, args.time_limit, args.workers, args.grace, seed=0)
    wall = time.perf_counter() - t
    summaries = {
        v: summarise([r for r in results if r.get("variant") == v], args.families) for v in variants
    }
    summary = summaries[variants[0]]
    print_table(summaries, args.count, args.time_limit)
    print(f"\nwall time {wall:.0f} s with {args.workers} workers")
    if args.json is not None:
        payload = {
            "families": summary,
            "variants": summaries,
            "config": {
                "count": args.count,
                "time_limit": args.time_limit,
                "workers": args.workers,
                "seed": args.seed,
                "solver": "LAZY(bfs, astar)",
                "variants": variants,
                "wall_seconds": wall,
            },
            "problems": results,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2, default=str))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
