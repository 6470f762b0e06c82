"""Benchmark: PDDLStream's own example files on lazytamp: what parses, and what LAZY solves.

Every PDDLStream-format file pair under a folder (default ``DEFAULT_ROOT``: PDDLStream's
examples kept beside the repository; skipped cleanly when absent) is read: a folder with one
domain file (``domain*.pddl``) and its stream files (``stream*.pddl``) is one pair, its stream
files read together as PDDLStream's ``stream_pddl`` list.  Per pair: whether the domain and the
streams parse (else the first error, with file:line:col), what they declare (actions, axioms,
streams, rules, functions, fluent streams, optimizers), and what LAZY would refuse when planning.

Then the problems this script poses on the examples it knows (samplers written from the facts
in the examples' README: ``continuous_tamp``, ``discrete_tamp``) are solved through the
PDDLStream entry point (``lazytamp.planner.pddlstream.solve``, LAZY with A* and h_add): status,
plan, cost, time and LAZY's message, unsolved ones included.

    .venv/bin/python bench/pddlstream_examples.py --json bench/results/pddlstream_examples.json
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lazytamp.planner.pddl.model import PDDLError, StreamFile
from lazytamp.planner.pddl.parser import load_domain, load_streams, merge_streams
from lazytamp.planner.pddlstream import And, Or, PDDLProblem, from_fn, from_gen_fn, from_test

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_ROOT = (ROOT / ".." / "shared" / "benchmarks" / "pddlstream").resolve()


@dataclass(frozen=True)
class Pair:
    folder: Path
    domain: Path
    streams: tuple[Path, ...]


def find_pairs(root: Path) -> list[Pair]:
    """Each folder under ``root`` holding one ``domain*.pddl`` and some ``stream*.pddl``."""
    pairs = []
    for folder in sorted({p.parent for p in root.rglob("*.pddl")}):
        domains = sorted(folder.glob("domain*.pddl"))
        streams = tuple(sorted(folder.glob("stream*.pddl")))
        if len(domains) == 1 and streams:
            pairs.append(Pair(folder, domains[0], streams))
    return pairs


def refused(streams: StreamFile) -> list[str]:
    """What LAZY refuses when planning with these streams."""
    return [f"optimizer {o.name!r} at {o.loc}" for o in streams.optimizers]


def coverage(pair: Pair, root: Path) -> dict[str, Any]:
    """Whether the pair parses, what it declares, what planning would refuse."""
    out: dict[str, Any] = {
        "pair": str(pair.folder.relative_to(root)) if pair.folder != root else ".",
        "domain": pair.domain.name,
        "streams": [p.name for p in pair.streams],
    }
    try:
        domain = load_domain(pair.domain)
        out["domain_parses"] = True
        streams = merge_streams([load_streams(p, domain) for p in pair.streams])
        out["streams_parse"] = True
    except PDDLError as exc:
        out.setdefault("domain_parses", False)
        out.setdefault("streams_parse", False)
        out["error"] = str(exc)
        return out
    out["declares"] = {
        "actions": len(domain.actions),
        "axioms": len(domain.axioms),
        "streams": sum(1 for s in streams.streams if not s.rule),
        "rules": sum(1 for s in streams.streams if s.rule),
        "functions": len(streams.functions),
        "fluent_streams": sum(1 for s in streams.streams if s.fluents),
        "optimizers": len(streams.optimizers),
    }
    out["refused_when_planning"] = refused(streams)
    return out


# ---------------------------------------------------------------------------
# Problems on the examples (samplers from the examples' README facts)


def continuous_tamp(
    folder: Path, regions: dict[str, tuple[float, float]], blocks: dict[str, float], goal: Any
) -> PDDLProblem:
    """A line world: 2 x 2 blocks at (x, 0), regions as x intervals, one grasp (0, -2.5), IK
    (x, 5) above the block, straight-line motions costing 10 + the L1 distance."""
    rng = np.random.default_rng(0)

    def s_region(b: str, r: str) -> Iterator[tuple[tuple[float, float]]]:
        lo, hi = regions[r]
        while hi - lo >= 2.0:
            yield ((float(rng.uniform(lo + 1.0, hi - 1.0)), 0.0),)

    def inside(b: str, p: tuple[float, float], r: str) -> bool:
        return regions[r][0] <= p[0] - 1.0 and p[0] + 1.0 <= regions[r][1]

    stream_map = {
        "s-region": from_gen_fn(s_region),
        "s-grasp": from_fn(lambda b: ((0.0, -2.5),)),
        "s-ik": from_fn(lambda b, p, g: ((p[0], 5.0),)),
        "s-motion": from_fn(lambda q1, q2: ((q1, q2),)),
        "t-cfree": from_test(lambda b1, p1, b2, p2: b1 == b2 or abs(p1[0] - p2[0]) > 2.0),
        "t-region": from_test(inside),
        "Dist": lambda q1, q2: 10.0 + abs(q1[0] - q2[0]) + abs(q1[1] - q2[1]),
    }
    q0 = (-5.0, 6.0)
    init: list[tuple[Any, ...]] = [
        ("Robot", "r0"),
        ("CanMove", "r0"),
        ("Conf", q0),
        ("AtConf", "r0", q0),
        ("HandEmpty", "r0"),
        ("=", ("total-cost",), 0),
        ("=", ("Cost",), 1),
    ]
    for b, x in blocks.items():
        init += [("Block", b), ("Pose", b, (x, 0.0)), ("AtPose", b, (x, 0.0))]
        init += [("Placeable", b, r) for r in regions]
    init += [("Region", r) for r in regions]
    return PDDLProblem(
        folder / "domain.pddl",
        {},
        folder / "stream.pddl",
        stream_map,
        init,
        And(goal, ("AtConf", "r0", q0)),
    )


def discrete_tamp(
    folder: Path, blocks: dict[str, int], goal: Any, extra: int | None
) -> PDDLProblem:
    """Grid poses (x, 0) for x = 0, 1, ...; IK puts the conf one cell above the pose; two poses
    are collision-free when they differ; a move costs the L1 distance."""

    def poses() -> Iterator[tuple[tuple[int, int]]]:
        for x in itertools.count(len(blocks)):
            yield ((x, 0),)

    stream_map = {
        "sample-pose": from_gen_fn(poses),
        "inverse-kinematics": from_fn(lambda p: ((p[0], p[1] + 1),)),
        "test-cfree": from_test(lambda p1, p2: p1 != p2),
        "Distance": lambda q1, q2: abs(q1[0] - q2[0]) + abs(q1[1] - q2[1]),
    }
    q0 = (0, 5)
    init: list[tuple[Any, ...]] = [
        ("CanMove",),
        ("Conf", q0),
        ("AtConf", q0),
        ("HandEmpty",),
        ("=", ("total-cost",), 0),
    ]
    for b, x in blocks.items():
        init += [("Block", b), ("Pose", (x, 0)), ("AtPose", b, (x, 0))]
    if extra is not None:
        init.append(("Pose", (extra, 0)))
    return PDDLProblem(
        folder / "domain.pddl",
        {"q100": (100, 100)},
        folder / "stream.pddl",
        stream_map,
        init,
        goal,
    )


GREY, RED = (-10.0, 10.0), (5.0, 10.0)
PROBLEMS: dict[str, dict[str, Callable[[Path], PDDLProblem]]] = {
    "continuous_tamp": {
        "tight": lambda f: continuous_tamp(
            f,
            {"grey": GREY, "red": RED},
            {"a": 0.0, "b": -3.0},
            And(("In", "a", "red"), ("In", "b", "red")),
        ),
        "blocked": lambda f: continuous_tamp(
            f, {"grey": GREY, "red": RED}, {"a": 0.0, "b": 7.5, "c": -9.0}, ("In", "a", "red")
        ),
        "dual": lambda f: continuous_tamp(
            f,
            {"grey": GREY, "red": (-10.0, -8.5), "green": (5.0, 10.0)},
            {"a": 0.0, "b": -3.0},
            And(
                Or(("In", "a", "red"), ("In", "a", "green")),
                Or(("In", "b", "red"), ("In", "b", "green")),
            ),
        ),
    },
    "discrete_tamp": {
        "pick": lambda f: discrete_tamp(f, {"b0": 0, "b1": 1}, ("Holding", "b0"), None),
        "move-one": lambda f: discrete_tamp(f, {"b0": 0}, ("AtPose", "b0", (3, 0)), 3),
    },
}


def solve_problem(name: str, problem: PDDLProblem, time_limit: float) -> dict[str, Any]:
    from lazytamp.planner.pddlstream import PDDLStreamError, solve

    t0 = time.perf_counter()
    try:
        solution = solve(problem, max_time=time_limit)
    except (PDDLStreamError, PDDLError) as exc:
        return {"problem": name, "status": "refused", "message": str(exc)}
    result = solution.result
    out: dict[str, Any] = {
        "problem": name,
        "status": result.status if result is not None else "unknown",
        "solved": solution.plan is not None,
        "seconds": round(time.perf_counter() - t0, 3),
        "message": result.message if result is not None else "",
    }
    if solution.plan is not None:
        out["length"] = len(solution.plan)
        out["cost"] = solution.cost
        out["plan"] = [f"{a.name} {' '.join(map(str, a.args))}" for a in solution.plan]
    if result is not None:
        out["skeletons"] = result.stats.skeletons
        out["stream_evaluations"] = result.stats.stream_evaluations
    return out


def _shown(root: Path) -> str:
    """``root`` as the report names it: relative to the repository's parent folder where it lies
    below it (``../shared/...``), so a committed report names no folder of one machine."""
    try:
        return str(Path("..") / root.resolve().relative_to(ROOT.parent))
    except ValueError:
        return str(root)


def report(root: Path, time_limit: float) -> dict[str, Any]:
    """The coverage of every pair under ``root`` and the results of the posed problems."""
    if not root.is_dir():
        return {"root": _shown(root), "skipped": f"{_shown(root)} is absent"}
    pairs = find_pairs(root)
    rows = [coverage(p, root) for p in pairs]
    solved = []
    for pair, row in zip(pairs, rows, strict=True):
        posed = PROBLEMS.get(pair.folder.name, {})
        if not posed or not row.get("streams_parse"):
            continue
        for name, build in posed.items():
            solved.append(solve_problem(f"{row['pair']}/{name}", build(pair.folder), time_limit))
    return {
        "root": _shown(root),
        "settings": {"time_limit_s": time_limit, "config": "LAZY(A*, h_add), seed 0"},
        "pairs": rows,
        "parsed": sum(1 for r in rows if r.get("streams_parse")),
        "total": len(rows),
        "problems": solved,
        "problems_solved": sum(1 for s in solved if s.get("solved")),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", nargs="?", type=Path, default=DEFAULT_ROOT)
    parser.add_argument("--json", type=Path, help="write the report here")
    parser.add_argument("--time-limit", type=float, default=20.0, help="per problem (s)")
    args = parser.parse_args(argv)
    figures = report(args.root, args.time_limit)
    if "skipped" in figures:
        print(f"skipped: {figures['skipped']}")
    else:
        print(f"parse coverage: {figures['parsed']} of {figures['total']} pairs under {args.root}")
        for row in figures["pairs"]:
            status = "ok" if row.get("streams_parse") else f"FAILS: {row.get('error')}"
            refusal = "; ".join(row.get("refused_when_planning", []))
            print(
                f"  {row['pair']}: {status}" + (f" (planning refuses {refusal})" if refusal else "")
            )
        print(f"problems solved: {figures['problems_solved']} of {len(figures['problems'])}")
        for p in figures["problems"]:
            extra = f", cost {p['cost']:g}, {p['length']} actions" if p.get("solved") else ""
            print(f"  {p['problem']}: {p['status']}{extra} ({p.get('seconds', 0)} s)")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
