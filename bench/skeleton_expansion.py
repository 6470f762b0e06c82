"""Skeleton-search expansion speed: LAZY's successor function with lazy stream instantiation.

Paper, Section "Lazy Stream Instantiation in Skeleton Search".  Builds a problem with N blocks
on one of two PDDLStream domains and runs best-first search (A*, unit costs, h on the
optimistic problem) over ``lazytamp.planner.lazy.skeleton.SkeletonSpace`` up to a number of
expansions, reporting expansions and generated children per second, with h_add and with h = 0 side by
side in the same run (the ratio is the share of time the heuristic costs).

    .venv/bin/python bench/skeleton_expansion.py --domain pickplace --blocks 10 --json out.json
    .venv/bin/python bench/skeleton_expansion.py --domain rearrangement --blocks 10 --profile
    .venv/bin/python bench/skeleton_expansion.py --domain rearrangement --blocks 10 --baseline 4bb176f

``--baseline REF`` (a git revision, checked out once as a detached worktree under the system
temp folder, or the path of a checkout) runs that checkout's own copy of this script, which
measures that checkout's planner on its own problem files, in fresh processes, alternating
with this tree's ``--repeat`` times, and reports the median
per-CPU-second rates of both side by side with their ratio (new / baseline) and whether both
searched the same tree (same expansions, generated children and status).

Timing starts after ``gc.collect()``, so garbage left by setup (the heuristic's compilation) is
not collected inside the timed search.  The cyclic garbage collector is still a large share of
the search time: every child keeps about one ``StreamInstance`` per stream of its action and
full collections walk all of them, and all import-time objects.  With ``--gc-freeze`` the
process calls ``gc.freeze()`` after building the problem (what a long-running application does
so that full collections skip import-time objects); use it on both sides or neither.

``--memory`` adds, per heuristic, an untimed run of the same search under ``tracemalloc``: the
bytes the search leaves allocated (the tree, the closed list, the space's memos; after
``gc.collect()``) per generated node.  With ``--baseline`` it is measured for both planners by
this script (``--planner PATH`` measures the planner of another checkout on this script's
problems; the baseline's own script may predate the option).

Domains: ``pickplace`` (tests/planner/data/pickplace: grasp / pose / ik streams and a
collision test per other block) and ``rearrangement`` (domains/rearrangement: the 7-DoF
domain's PDDL with grasp, ik, placement, motion and per-object trajectory / pose tests), both
planned as the project's domains are (``PDDLStreamProblem.known_values`` off); and
``continuous_tamp`` (PDDLStream's example files kept beside the repository, through
``lazytamp.planner.pddlstream.to_problem``, so with known-value binding on): N blocks 3 apart on
the grey region, the first ``--goal-blocks`` to put in a red region beside it, the robot back at
its start conf (``bench/pddlstream_examples.py``'s line world; ``--baseline`` does not apply).
Samplers are never called: skeleton search is purely symbolic.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

from checkouts import baseline_tree, use_packages_of

ROOT = Path(__file__).resolve().parents[1]


# this script measures the planner of the checkout it sits in, or of ``--planner PATH``
use_packages_of(
    Path(sys.argv[sys.argv.index("--planner") + 1]).resolve() if "--planner" in sys.argv else ROOT
)

from lazytamp.planner.lazy.skeleton import SkeletonSpace  # noqa: E402
from lazytamp.planner.pddl.model import And, Atom  # noqa: E402
from lazytamp.planner.pddl.parser import load_domain, load_streams  # noqa: E402
from lazytamp.planner.search import best_first_search  # noqa: E402
from lazytamp.planner.structs import PDDLStreamProblem  # noqa: E402

# the checkout whose planner is measured (links resolved)
PLANNER = str(
    Path(sys.modules["lazytamp.planner.lazy.skeleton"].__file__ or "").resolve().parents[2]
)


def _a(pred: str, *args: str) -> Atom:
    return Atom(pred, tuple(args))


def pickplace_problem(n: int, goal_blocks: int) -> PDDLStreamProblem:
    data = ROOT / "tests" / "planner" / "data" / "pickplace"
    domain = load_domain(data / "domain.pddl")
    streams = load_streams(data / "stream.pddl", domain)
    init = {_a("handempty")} | {_a("region", r) for r in ("red", "blue", "green")}
    for i in range(1, n + 1):
        b, p = f"b{i}", f"p{i}"
        init |= {_a("block", b), _a("pose", b, p), _a("atpose", b, p)}
        init.add(_a("supported", b, p, "red"))
    goal = And(tuple(_a("on", f"b{i}", "blue") for i in range(1, goal_blocks + 1)))
    return PDDLStreamProblem(domain, streams, {}, frozenset(init), goal, name=f"pickplace-{n}")


def rearrangement_problem(n: int, goal_blocks: int) -> PDDLStreamProblem:
    data = ROOT / "domains" / "rearrangement"
    domain = load_domain(data / "domain.pddl")
    streams = load_streams(data / "stream.pddl", domain)
    tables = ("red", "blue", "green", "purple")
    init = {_a("handempty"), _a("conf", "q0"), _a("atconf", "q0")}
    init |= {_a("table", t) for t in tables}
    for i in range(1, n + 1):
        b, p, t = f"b{i}", f"p{i}", tables[i % 2]
        init |= {_a("block", b), _a("pose", b, p), _a("atpose", b, p), _a("clear", b)}
        init |= {_a("supported", b, p, t), _a("on", b, t)}
    goal = And(tuple(_a("on", f"b{i}", "green") for i in range(1, goal_blocks + 1)))
    return PDDLStreamProblem(domain, streams, {}, frozenset(init), goal, name=f"rearr-{n}")


def continuous_tamp_problem(n: int, goal_blocks: int) -> PDDLStreamProblem:
    import pddlstream_examples as ex

    from lazytamp.planner.pddlstream import And as PAnd
    from lazytamp.planner.pddlstream import to_problem

    folder = ex.DEFAULT_ROOT / "continuous_tamp"
    if not folder.is_dir():
        raise SystemExit(f"continuous_tamp: {folder} is absent")
    end = -10.0 + 3.0 * n + 1.0
    world = ex.LineWorld(
        {"grey": (-10.0, end), "red": (end, end + 3.0 * goal_blocks + 1.0)},
        {f"b{i}": -8.5 + 3.0 * i for i in range(n)},
        PAnd(*(("In", f"b{i}", "red") for i in range(goal_blocks))),
        {"r0": ex.Q0},
    )
    problem = to_problem(ex.continuous_tamp(folder, world))
    problem.name = f"continuous_tamp-{n}"
    return problem


def run(problem: PDDLStreamProblem, heuristic: str, cap: int) -> dict[str, float | int | str]:
    t0 = time.perf_counter()
    space = SkeletonSpace(problem, heuristic=heuristic)
    t1 = time.perf_counter()
    gc.collect()  # setup's garbage is not the search's
    t1 = time.perf_counter()
    c1 = time.process_time()
    result = best_first_search(
        space,
        lambda n: (n.depth + space.heuristic(n), n.node_id),
        should_stop=lambda: space.expansions >= cap,
    )
    t2 = time.perf_counter()
    cpu = time.process_time() - c1
    dt = t2 - t1
    return {
        "heuristic": heuristic,
        "status": result.status,
        "plan_length": len(result.node.skeleton()) if result.node else -1,
        "setup_s": round(t1 - t0, 4),
        "search_s": round(dt, 4),
        "expansions": space.expansions,
        "generated": space.generated,
        "cpu_s": round(cpu, 4),
        "expansions_per_s": round(space.expansions / dt, 1),
        "generated_per_s": round(space.generated / dt, 1),
        # per CPU second: robust when other processes share the cores
        "expansions_per_cpu_s": round(space.expansions / cpu, 1),
        "generated_per_cpu_s": round(space.generated / cpu, 1),
    }


def bytes_per_generated(problem: PDDLStreamProblem, heuristic: str, cap: int) -> float:
    """Bytes left allocated by the search of ``run`` (untimed, under ``tracemalloc``) per
    generated node: what the tree and the space's memos keep."""
    space = SkeletonSpace(problem, heuristic=heuristic)
    gc.collect()
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    best_first_search(
        space,
        lambda n: (n.depth + space.heuristic(n), n.node_id),
        should_stop=lambda: space.expansions >= cap,
    )
    gc.collect()
    after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    return round((after - before) / max(space.generated, 1), 1)


def _memory_of(tree: Path, args: argparse.Namespace) -> list[float]:
    """``bytes_per_generated`` of ``tree``'s planner (hadd, zero) on this script's problems."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "row.json"
        cmd = [sys.executable, str(Path(__file__).resolve()), "--planner", str(tree)]
        cmd += ["--domain", args.domain, "--blocks", str(args.blocks), "--memory-only"]
        cmd += ["--expansions", str(args.expansions), "--json", str(out)]
        if args.goal_blocks is not None:
            cmd += ["--goal-blocks", str(args.goal_blocks)]
        subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True)
        summary = json.loads(out.read_text())
        if Path(summary["planner"]) != tree.resolve():
            raise SystemExit(f"measured {summary['planner']}, expected the planner of {tree}")
        return [r["bytes_per_generated"] for r in summary["runs"]]


def _baseline_tree(ref: str) -> Path:
    return baseline_tree(ref, "bench/skeleton_expansion.py")


def _measure_in(tree: Path, args: argparse.Namespace) -> dict:
    """``tree``'s own copy of this script in a fresh process: it measures ``tree``'s planner
    (a checkout from before the ``lazytamp`` package name imports ``planner`` from its root)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "row.json"
        cmd = [sys.executable, str(tree / "bench" / "skeleton_expansion.py")]
        cmd += ["--domain", args.domain, "--blocks", str(args.blocks)]
        cmd += ["--expansions", str(args.expansions), "--json", str(out)]
        if args.goal_blocks is not None:
            cmd += ["--goal-blocks", str(args.goal_blocks)]
        if args.gc_freeze:
            cmd.append("--gc-freeze")
        subprocess.run(cmd, cwd=tree, check=True, capture_output=True)
        summary = json.loads(out.read_text())
        if Path(summary["planner"]) != tree.resolve():
            raise SystemExit(f"measured {summary['planner']}, expected the planner of {tree}")
        return summary


def compare(args: argparse.Namespace) -> dict:
    """This tree's code against ``args.baseline``'s, alternating fresh processes."""
    base = _baseline_tree(args.baseline)
    runs: dict[str, list[dict]] = {"baseline": [], "new": []}
    for _ in range(args.repeat):
        runs["baseline"].append(_measure_in(base, args))
        runs["new"].append(_measure_in(ROOT, args))
    rows = []
    metrics = ("expansions_per_cpu_s", "generated_per_cpu_s")
    for i, h in enumerate(("hadd", "zero")):
        row: dict[str, object] = {"heuristic": h}
        for m in metrics:
            b = statistics.median(r["runs"][i][m] for r in runs["baseline"])
            n = statistics.median(r["runs"][i][m] for r in runs["new"])
            row[f"baseline_{m}"] = b
            row[f"new_{m}"] = n
            row[f"ratio_{m}"] = round(n / b, 2)
        same = {
            (r["runs"][i]["expansions"], r["runs"][i]["generated"], r["runs"][i]["status"])
            for rs in runs.values()
            for r in rs
        }
        row["same_search"] = len(same) == 1  # identical expansions / generated / status
        rows.append(row)
    if args.memory:
        for side, tree in (("baseline", base), ("new", ROOT)):
            for row, b in zip(rows, _memory_of(tree, args), strict=True):
                row[f"{side}_bytes_per_generated"] = b
    return {
        "domain": args.domain,
        "blocks": args.blocks,
        "expansions_cap": args.expansions,
        "baseline": args.baseline,
        "repeat": args.repeat,
        "gc_freeze": args.gc_freeze,
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--domain", choices=("pickplace", "rearrangement", "continuous_tamp"), default="pickplace"
    )
    ap.add_argument("--blocks", type=int, default=10)
    ap.add_argument("--goal-blocks", type=int, default=None, help="blocks to move (default all)")
    ap.add_argument("--expansions", type=int, default=500, help="stop after this many")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--profile", action="store_true", help="pyinstrument profile of the h_add run")
    ap.add_argument("--baseline", default=None, help="git revision or checkout to compare with")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each side with --baseline")
    ap.add_argument("--gc-freeze", action="store_true", help="gc.freeze() after the imports")
    ap.add_argument("--memory", action="store_true", help="also bytes kept per generated node")
    ap.add_argument("--memory-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--planner", type=Path, default=None, help="measure this checkout's planner")
    args = ap.parse_args(argv)
    if args.baseline is not None:
        summary = compare(args)
        print(json.dumps({k: v for k, v in summary.items() if k != "rows"}))
        for row in summary["rows"]:
            print(json.dumps(row))
        if args.json:
            args.json.write_text(json.dumps(summary, indent=2))
        return 0
    make = {
        "pickplace": pickplace_problem,
        "rearrangement": rearrangement_problem,
        "continuous_tamp": continuous_tamp_problem,
    }[args.domain]
    goal_blocks = args.goal_blocks if args.goal_blocks is not None else args.blocks
    problem = make(args.blocks, goal_blocks)
    if args.gc_freeze:
        gc.collect()
        gc.freeze()
    if args.memory_only:
        runs = [
            {
                "heuristic": h,
                "bytes_per_generated": bytes_per_generated(problem, h, args.expansions),
            }
            for h in ("hadd", "zero")
        ]
        summary = {"domain": args.domain, "blocks": args.blocks, "planner": PLANNER, "runs": runs}
        print(json.dumps(summary))
        if args.json:
            args.json.write_text(json.dumps(summary, indent=2))
        return 0
    rows = []
    for h in ("hadd", "zero"):
        if args.profile and h == "hadd":
            from pyinstrument import Profiler

            prof = Profiler()
            prof.start()
            row = run(problem, h, args.expansions)
            prof.stop()
            print(prof.output_text(unicode=False, color=False, show_all=False))
        else:
            row = run(problem, h, args.expansions)
        if args.memory:
            row["bytes_per_generated"] = bytes_per_generated(problem, h, args.expansions)
        rows.append(row)
        print(json.dumps(row))
    ratio = rows[0]["expansions_per_cpu_s"] / rows[1]["expansions_per_cpu_s"]
    summary = {
        "domain": args.domain,
        "blocks": args.blocks,
        "planner": PLANNER,
        "known_values": problem.known_values,
        "runs": rows,
        "hadd_over_zero": ratio,
    }
    print(f"expansions per CPU second, with h_add / without heuristic: {ratio:.2f}")
    if args.json:
        args.json.write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
