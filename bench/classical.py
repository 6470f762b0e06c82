"""Benchmark: our classical search core against pyperplan, side by side in the same run.

Greedy best-first search with h_add on both planners, on IPC tasks of blocks, gripper,
logistics, miconic and depot (one folder per domain, ``domain.pddl`` and ``task*.pddl``, under
``--benchmarks DIR``; by default a ``shared/benchmarks/classical`` folder beside the
repository, where the IPC tasks are kept on the project's machines).  Per task: expansions, search seconds and
expansions per second of both, and the ratio (ours / pyperplan); our plan is
validated by the independent lifted plan checker (lazytamp.planner.classical.validate).
Also: parse + ground time on the largest task, for both.

    .venv/bin/python bench/classical.py [--json PATH] [--cap S] [--tasks blocks/task05 ...]

Also per task: heuristic evaluations per second (pyperplan computes h for every
successor it generates, we compute it once per new state and skip closed children,
so the evaluation rate isolates the speed of h_add itself).

Only the search is timed on both sides: grounding, the heuristic's construction
and numba's first-call compilation happen before (numba's compile time is
reported separately).  pyperplan is capped per task (``--cap``, default 60 s): a
task it does not solve in time is reported and left out of the median.
"""

from __future__ import annotations

import argparse
import json
import logging
import re
import statistics
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]

DEFAULT_BENCHMARKS = REPO / ".." / "shared" / "benchmarks" / "classical"

DEFAULT_TASKS = [
    *(f"blocks/task{n}" for n in ("22", "25", "29", "31", "34")),
    *(f"gripper/task{n}" for n in ("12", "15", "17", "20")),
    *(f"logistics/task{n}" for n in ("20", "22", "24", "27")),
    *(f"miconic/task{n}" for n in ("20", "24", "27", "30")),
    *(f"depot/task{n}" for n in ("02", "03", "07", "13")),
]


class _Cap(Exception):
    pass


class _ExpansionLog(logging.Handler):
    """pyperplan logs "N Nodes expanded" at the end of its A*/GBFS; read it from there."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.expansions: int | None = None

    def emit(self, record: logging.LogRecord) -> None:
        m = re.match(r"(\d+) Nodes expanded", record.getMessage())
        if m:
            self.expansions = int(m.group(1))


def files_of(bench: Path, name: str) -> tuple[Path, Path]:
    domain, task = name.split("/")
    folder = bench / domain
    dfile = folder / "domain.pddl"
    if not dfile.exists():
        dfile = folder / f"domain{task[-2:]}.pddl"
    return dfile, folder / f"{task}.pddl"


def pyperplan_load_and_ground(dfile: Path, pfile: Path) -> tuple[Any, float, float]:
    """pyperplan's parser and grounder on one task: (task, parse s, ground s)."""
    from pyperplan.grounding import ground as pp_ground
    from pyperplan.pddl.parser import Parser

    t0 = time.perf_counter()
    parser = Parser(str(dfile), str(pfile))
    problem = parser.parse_problem(parser.parse_domain())
    t1 = time.perf_counter()
    task = pp_ground(problem)
    return task, t1 - t0, time.perf_counter() - t1


def load_and_ground(dfile: Path, pfile: Path) -> tuple[Any, Any, Any, float, float]:
    """Our parser and grounder on one task: (domain, problem, task, parse s, ground s)."""
    from lazytamp.planner.classical.grounding import ground
    from lazytamp.planner.pddl import load_domain, load_problem

    t0 = time.perf_counter()
    domain = load_domain(dfile)
    problem = load_problem(pfile, domain)
    t1 = time.perf_counter()
    task = ground(domain, problem)
    return domain, problem, task, t1 - t0, time.perf_counter() - t1


def run_pyperplan(dfile: Path, pfile: Path, cap: float) -> dict:
    from pyperplan.heuristics.relaxation import hAddHeuristic
    from pyperplan.search.a_star import greedy_best_first_search

    task, parse_s, ground_s = pyperplan_load_and_ground(dfile, pfile)
    heuristic = hAddHeuristic(task)
    deadline = [0.0]
    calls = [0]

    def capped(node):
        calls[0] += 1
        if not calls[0] & 63 and time.perf_counter() > deadline[0]:
            raise _Cap
        return heuristic(node)

    handler = _ExpansionLog()
    root = logging.getLogger()
    old_level, old_handlers = root.level, root.handlers[:]
    root.handlers = [handler]
    root.setLevel(logging.INFO)
    try:
        start = time.perf_counter()
        deadline[0] = start + cap
        try:
            solution = greedy_best_first_search(task, capped)
            status = "solved" if solution is not None else "exhausted"
        except _Cap:
            solution, status = None, "cap"
        seconds = time.perf_counter() - start
    finally:
        root.handlers = old_handlers
        root.setLevel(old_level)
    return {
        "status": status,
        "expansions": handler.expansions,
        "seconds": seconds,
        "plan_length": None if solution is None else len(solution),
        "evaluations": calls[0],
        "parse_seconds": parse_s,
        "ground_seconds": ground_s,
        "operators": len(task.operators),
        "facts": len(task.facts),
    }


def run_ours(dfile: Path, pfile: Path) -> dict:
    from lazytamp.planner.classical.planning import search_task
    from lazytamp.planner.classical.validate import check_plan

    domain, problem, task, parse_s, ground_s = load_and_ground(dfile, pfile)
    result = search_task(task, search="bfs", priority="gbfs", heuristic="hadd")
    check = check_plan(domain, problem, result.plan) if result.plan is not None else None
    return {
        "status": result.status,
        "expansions": result.expansions,
        "generated": result.generated,
        "seconds": result.seconds,
        "plan_length": None if result.plan is None else len(result.plan),
        "plan_valid": None if check is None else check.valid,
        "evaluations": result.extra["evaluations"],
        "parse_seconds": parse_s,
        "ground_seconds": ground_s,
        "operators": len(task.operators),
        "facts": task.num_facts,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", default=None, metavar="PATH")
    ap.add_argument("--cap", type=float, default=60.0, help="pyperplan's time cap per task (s)")
    ap.add_argument("--tasks", nargs="*", default=DEFAULT_TASKS)
    ap.add_argument("--benchmarks", type=Path, default=DEFAULT_BENCHMARKS, metavar="DIR")
    args = ap.parse_args(argv)
    bench: Path = args.benchmarks
    if not bench.is_dir():
        print(f"benchmarks not found: {bench}", file=sys.stderr)
        return 2

    t = time.perf_counter()
    import lazytamp.planner.heuristics.relaxed  # noqa: F401  (compiles or loads the numba kernels)

    jit_seconds = time.perf_counter() - t
    print(f"numba kernels ready in {jit_seconds:.2f} s (import + compile/cache load, untimed)")

    rows = []
    header = (
        f"{'task':18} {'ours exp':>9} {'ours s':>8} {'ours exp/s':>11} "
        f"{'pp exp':>9} {'pp s':>8} {'pp exp/s':>9} {'ratio':>7} {'h ratio':>7} {'len o/p':>8} valid"
    )
    print(header)
    for name in args.tasks:
        dfile, pfile = files_of(bench, name)
        pp = run_pyperplan(dfile, pfile, args.cap)
        ours = run_ours(dfile, pfile)
        ours_rate = ours["expansions"] / ours["seconds"] if ours["seconds"] > 0 else None
        pp_rate = (
            pp["expansions"] / pp["seconds"]
            if pp["status"] == "solved" and pp["expansions"] and pp["seconds"] > 0
            else None
        )
        ratio = ours_rate / pp_rate if ours_rate and pp_rate else None
        ours_eval = ours["evaluations"] / ours["seconds"] if ours["seconds"] > 0 else None
        pp_eval = pp["evaluations"] / pp["seconds"] if pp["seconds"] > 0 else None
        eval_ratio = ours_eval / pp_eval if ours_eval and pp_eval else None
        row = {
            "task": name,
            "ours": ours,
            "pyperplan": pp,
            "ours_expansions_per_s": ours_rate,
            "pyperplan_expansions_per_s": pp_rate,
            "ratio_expansions_per_s": ratio,
            "ours_evaluations_per_s": ours_eval,
            "pyperplan_evaluations_per_s": pp_eval,
            "ratio_evaluations_per_s": eval_ratio,
        }
        rows.append(row)

        def fmt(x, spec):
            return format(x, spec) if x is not None else "-"

        print(
            f"{name:18} {ours['expansions']:>9} {ours['seconds']:>8.3f} {fmt(ours_rate, '>11.0f')} "
            f"{fmt(pp['expansions'], '>9')} {pp['seconds']:>8.3f} {fmt(pp_rate, '>9.0f')} "
            f"{fmt(ratio, '>7.1f')} {fmt(eval_ratio, '>7.1f')} "
            f"{fmt(ours['plan_length'], '>4')}/{fmt(pp['plan_length'], '<4')}"
            f" {ours['plan_valid']}",
            flush=True,
        )
    ratios = [r["ratio_expansions_per_s"] for r in rows if r["ratio_expansions_per_s"]]
    median = statistics.median(ratios) if ratios else None
    eval_ratios = [r["ratio_evaluations_per_s"] for r in rows if r["ratio_evaluations_per_s"]]
    eval_median = statistics.median(eval_ratios) if eval_ratios else None
    valid = all(r["ours"]["plan_valid"] for r in rows)

    # parse + ground on the largest task (by problem file size) of the five domains
    candidates = sorted(
        (
            p
            for d in ("blocks", "gripper", "logistics", "miconic", "depot")
            for p in (bench / d).glob("task*.pddl")
        ),
        key=lambda p: p.stat().st_size,
    )
    largest = candidates[-1]
    name = f"{largest.parent.name}/{largest.stem}"
    dfile, pfile = files_of(bench, name)
    _, _, gt, parse_s, ground_s = load_and_ground(dfile, pfile)
    logging.getLogger().setLevel(logging.WARNING)
    ptask, pp_parse_s, pp_ground_s = pyperplan_load_and_ground(dfile, pfile)
    largest_row = {
        "task": name,
        "ours_parse_seconds": parse_s,
        "ours_ground_seconds": ground_s,
        "ours_operators": len(gt.operators),
        "ours_facts": gt.num_facts,
        "pyperplan_parse_seconds": pp_parse_s,
        "pyperplan_ground_seconds": pp_ground_s,
        "pyperplan_operators": len(ptask.operators),
    }
    print(
        f"\nmedian speedup (expansions/s, ours / pyperplan) over {len(ratios)} tasks: "
        f"{median if median is not None else float('nan'):.1f}x; every plan valid: {valid}"
    )
    print(
        "median speedup (heuristic evaluations/s; pyperplan evaluates every successor, we once "
        f"per new state): {eval_median if eval_median is not None else float('nan'):.1f}x"
    )
    print(
        f"largest task {name}: ours parse {parse_s:.3f} s + ground {ground_s:.3f} s "
        f"({len(gt.operators)} operators); pyperplan parse {pp_parse_s:.3f} s + ground "
        f"{pp_ground_s:.3f} s ({len(ptask.operators)} operators)"
    )
    out = {
        "tasks": rows,
        "median_speedup_expansions_per_s": median,
        "median_speedup_evaluations_per_s": eval_median,
        "all_plans_valid": valid,
        "largest_task": largest_row,
        "numba_ready_seconds": jit_seconds,
        "pyperplan_cap_seconds": args.cap,
    }
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
