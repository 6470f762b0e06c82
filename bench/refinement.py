"""Refinement speed: the CPU time LAZY spends refining skeletons (Algorithm "Skeleton Refinement":
stream evaluations, i.e. IK, motion planning with its path verification and the per-object
collision tests) on rearrangement test problems.

Each of the first ``--count`` test problems of each family (generator seed ``--seed``, default
500: seeds the code was not tuned on) is solved once by ``lazy(problem, LazyConfig())`` (the
default configuration) with ``--time-limit`` seconds (default 30), in a fresh process; the
process measures the CPU time (``time.process_time``) of every ``Run.refine`` call (the wall
time is the run's ``stats.refine_seconds``), and replays each solution in the independent
validator (``lazytamp.domains.rearrangement.validator``).  Reported per problem: solved,
validated, refinement CPU and wall seconds, search seconds, stream evaluations, and a hash of
the plan's actions (trajectories included), so that two checkouts can be seen to find the same
plans.

    .venv/bin/python bench/refinement.py --json /tmp/refinement.json
    .venv/bin/python bench/refinement.py --baseline 923ad8b --json bench/results/refinement.json

``--baseline REF`` (a git revision, checked out once as a detached worktree under the system
temp folder, or the path of a checkout) also solves every problem with that checkout's
``planner`` and ``domains`` (imported through links first on ``sys.path``, see
``checkouts.use_packages_of``), one problem after the other, the two sides of a problem back to
back (which goes first alternates), and reports per
family the median refinement CPU seconds per solved problem of both, the median and the
overall (summed) ratio baseline / new over the problems both solved, and how many of those
got the identical plan.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from checkouts import baseline_tree, use_packages_of

ROOT = Path(__file__).resolve().parents[1]
FAMILIES = ("random", "stacking")


def solve(doc_path: Path, time_limit: float) -> dict[str, Any]:
    """Worker: solve one problem document with the default config; refinement CPU time from
    wrapping ``Run.refine``.  The ``lazytamp`` packages must already point at the checkout."""
    from lazytamp.domains.rearrangement.plan_format import load_plan
    from lazytamp.domains.rearrangement.plugin import PLUGIN
    from lazytamp.domains.rearrangement.validator import validate
    from lazytamp.domains.registry import ProblemDocument
    from lazytamp.planner.lazy import algorithm
    from lazytamp.planner.lazy.algorithm import lazy
    from lazytamp.planner.structs import LazyConfig

    cpu = {"refine": 0.0}
    refine = algorithm.Run.refine

    def timed_refine(self: Any, skeleton: Any) -> Any:
        c = time.process_time()
        try:
            return refine(self, skeleton)
        finally:
            cpu["refine"] += time.process_time() - c

    algorithm.Run.refine = timed_refine  # type: ignore[method-assign]  # measuring wrapper
    doc = ProblemDocument.model_validate_json(doc_path.read_text())
    checked = PLUGIN.check(doc)
    problem, streams = PLUGIN.build_streams(checked, seed=0)
    t, c = time.perf_counter(), time.process_time()
    result = lazy(problem, LazyConfig(), time_limit=time_limit, seed=0)
    elapsed, cpu_total = time.perf_counter() - t, time.process_time() - c
    row: dict[str, Any] = {
        "name": doc.name,
        "family": doc.family,
        "status": result.status,
        "solved": result.solved and elapsed <= time_limit,
        "seconds": round(elapsed, 4),
        "cpu_s": round(cpu_total, 4),
        "refine_cpu_s": round(cpu["refine"], 4),
        "refine_s": round(result.stats.refine_seconds, 4),
        "search_s": round(result.stats.search_seconds, 4),
        "stream_evaluations": result.stats.stream_evaluations,
        "skeletons": result.stats.skeletons,
        "collision_checks": streams.checker.checks,
        "valid": None,
        "plan_hash": None,
    }
    if result.solved:
        solution = PLUGIN.solution_to_json(checked, result)
        verdict = validate(checked, load_plan(solution))
        row["valid"] = verdict.valid
        row["violation"] = verdict.violation
        text = json.dumps(solution["actions"], sort_keys=True)
        row["plan_hash"] = hashlib.sha256(text.encode()).hexdigest()[:16]
    return row


def worker_main(args: argparse.Namespace) -> int:
    tree = Path(args.worker).resolve()
    use_packages_of(tree, ("planner", "domains"))
    row = solve(Path(args.doc), args.time_limit)
    import lazytamp.domains.rearrangement.streams as streams_module
    import lazytamp.planner.lazy.refine as refine_module

    for module in (streams_module, refine_module):  # measured the checkout asked for
        if not Path(module.__file__ or "").resolve().is_relative_to(tree):
            raise SystemExit(f"{module.__name__} came from {module.__file__}, not {tree}")
    row["tree"] = str(tree)
    print(json.dumps(row))
    return 0


def run_worker(tree: Path, doc: Path, time_limit: float) -> dict[str, Any]:
    """One problem with ``tree``'s code in a fresh process (crashes and overruns are rows)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(tree)]
    cmd += ["--doc", str(doc), "--time-limit", str(time_limit)]
    try:
        proc = subprocess.run(
            cmd, cwd=tree, capture_output=True, text=True, timeout=time_limit + 120
        )
    except subprocess.TimeoutExpired:
        return {"status": "killed", "solved": False, "tree": str(tree)}
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout)[-400:]
        return {"status": "crashed", "solved": False, "message": tail, "tree": str(tree)}
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def _median(values: list[float]) -> float | None:
    return round(statistics.median(values), 4) if values else None


def summarise(rows: list[dict[str, Any]], sides: list[str]) -> dict[str, Any]:
    """Per family and side: solved / validated counts, median refinement CPU per solved
    problem; with two sides, the ratios baseline / new over the problems both solved."""
    out: dict[str, Any] = {}
    for fam in dict.fromkeys(r["family"] for r in rows):
        rs = [r for r in rows if r["family"] == fam]
        fam_out: dict[str, Any] = {"problems": len(rs)}
        for side in sides:
            solved = [r[side] for r in rs if r[side].get("solved")]
            fam_out[side] = {
                "solved": len(solved),
                "validated": sum(1 for s in solved if s.get("valid")),
                "median_refine_cpu_s": _median([s["refine_cpu_s"] for s in solved]),
                "total_refine_cpu_s": round(sum(s["refine_cpu_s"] for s in solved), 3),
            }
        if len(sides) == 2:
            base, new = sides
            both = [r for r in rs if r[base].get("solved") and r[new].get("solved")]
            ratios = [r[base]["refine_cpu_s"] / max(r[new]["refine_cpu_s"], 1e-6) for r in both]
            fam_out["both_solved"] = len(both)
            fam_out["median_refine_cpu_s_both"] = {
                s: _median([r[s]["refine_cpu_s"] for r in both]) for s in sides
            }
            fam_out["median_ratio"] = _median(ratios)
            tb = sum(r[base]["refine_cpu_s"] for r in both)
            tn = sum(r[new]["refine_cpu_s"] for r in both)
            fam_out["total_ratio"] = round(tb / tn, 3) if tn > 0 else None
            fam_out["same_plan"] = sum(
                1 for r in both if r[base]["plan_hash"] == r[new]["plan_hash"]
            )
        out[fam] = fam_out
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--families", nargs="+", default=list(FAMILIES))
    ap.add_argument("--count", type=int, default=20, help="test problems per family")
    ap.add_argument("--seed", type=int, default=500, help="generator seed of the first problem")
    ap.add_argument("--time-limit", type=float, default=30.0, help="seconds per problem")
    ap.add_argument("--baseline", default=None, help="git revision or checkout to compare with")
    ap.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)  # a checkout: solve --doc
    ap.add_argument("--doc", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker is not None:
        return worker_main(args)
    use_packages_of(ROOT, ("domains",))
    from lazytamp.domains.rearrangement.plugin import PLUGIN

    trees = {"new": ROOT}
    if args.baseline is not None:
        trees = {"baseline": baseline_tree(args.baseline, "planner/lazy/refine.py"), **trees}
    sides = list(trees)
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for fam in args.families:
            for doc in PLUGIN.generate(fam, "test", args.count, args.seed):
                path = Path(tmp) / f"{doc.name}.json"
                path.write_text(doc.model_dump_json())
                # one side after the other, the first side alternating from problem to problem
                order = sides if len(rows) % 2 == 0 else sides[::-1]
                row: dict[str, Any] = {"name": doc.name, "family": fam}
                row.update({s: run_worker(trees[s], path, args.time_limit) for s in order})
                rows.append(row)
                print(
                    doc.name,
                    " ".join(
                        f"{s}: {row[s].get('status')} refine {row[s].get('refine_cpu_s', '-')} s"
                        for s in sides
                    ),
                    flush=True,
                )
    summary = summarise(rows, sides)
    for fam, s in summary.items():
        print(fam, json.dumps(s))
    if args.json is not None:
        payload = {
            "config": {
                "families": args.families,
                "count": args.count,
                "seed": args.seed,
                "split": "test",
                "time_limit": args.time_limit,
                "solver": "LazyConfig() (the default: bfs, A*, h_add, feedback costs)",
                "baseline": args.baseline,
                "trees": {s: str(t) for s, t in trees.items()},
                "wall_seconds": round(time.perf_counter() - t0, 1),
                "metric": "CPU seconds (time.process_time) inside Run.refine, per problem",
            },
            "summary": summary,
            "problems": rows,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2, default=str))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
