"""Benchmark: PDDLStream's own example files on lazytamp: what parses, and what LAZY solves.

Every PDDLStream-format file pair under a folder (default ``DEFAULT_ROOT``: PDDLStream's
examples kept beside the repository; skipped cleanly when absent) is read: a folder with one
domain file (``domain*.pddl``) and its stream files (``stream*.pddl``) is one pair, its stream
files read together as PDDLStream's ``stream_pddl`` list.  Per pair: whether the domain and the
streams parse (else the first error, with file:line:col), what they declare (actions, axioms,
streams, rules, functions, fluent streams, optimizers), and what LAZY would refuse when planning.

Then the problems this script poses on the examples it knows (the problems and samplers of the
``continuous_tamp`` and ``discrete_tamp`` domain plugins, written from the facts in the
examples' README) are solved on the examples' own files through the PDDLStream entry point
(``lazytamp.planner.pddlstream.solve``, LAZY with A* and h_add, known-value binding on as for
every PDDLStream problem): status, plan, cost, wall and CPU time and LAZY's message, unsolved
ones included.  continuous_tamp's problems are the six of its README (``WORLDS``), each solved
plan replayed on the line world's geometry (the plugin's ``replay``: ``valid``, else what
fails); discrete_tamp's (``DISCRETE``) on the grid (``discrete_replay``), one of them a place
while another block is down (the domain's ``Unsafe`` axiom over a negated test).  ``--seeds N``
solves each problem with seeds 0 .. N-1 (its samplers and LAZY seeded alike) and reports how
many were solved (and valid) and the median times.

    .venv/bin/python bench/pddlstream_examples.py --seeds 10 --json bench/results/pddlstream_examples.json
    .venv/bin/python bench/pddlstream_examples.py --seeds 5 --baseline 81d5944 --repeat 3 --json OUT

``--baseline REF`` (a git revision, checked out once as a detached worktree under the system temp
folder, or the path of a checkout) runs that checkout's own copy of this script on its own
planner and domain plugins, in fresh processes alternating with this tree's ``--repeat`` times,
and adds a ``baseline`` section: per posed problem the median over the repeats of each side's
median CPU time over the seeds, their ratio (new / baseline) and whether both sides gave the same
results (status, plan cost and replay verdict of every seed).  CPU time, not wall time: the cores are
shared.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lazytamp.domains.continuous_tamp import scene, world
from lazytamp.domains.discrete_tamp import scene as discrete_scene
from lazytamp.domains.discrete_tamp import world as discrete
from lazytamp.domains.registry import get_domain
from lazytamp.planner.pddl.model import PDDLError, StreamFile
from lazytamp.planner.pddl.parser import load_domain, load_streams, merge_streams
from lazytamp.planner.pddlstream import PDDLProblem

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

# continuous_tamp's line world lives in its domain plugin (samplers, problems, replay)
GRASP, CARRY, Q0 = world.GRASP, world.CARRY, world.Q0
LineWorld = world.LineWorld
replay = world.replay


def continuous_tamp(folder: Path, line: LineWorld, seed: int = 0) -> PDDLProblem:
    """A line world over ``folder``'s domain and stream files, samplers seeded by ``seed``."""
    return world.pddl_problem(folder / "domain.pddl", folder / "stream.pddl", line, seed)


def named_world(name: str, seed: int) -> LineWorld:
    """The line world of the example's problem ``name`` (cook's blocks drawn from ``seed``)."""
    plugin = get_domain(scene.DOMAIN)
    return scene.world_of(plugin.check(scene.problem(name, seed)))


def discrete_tamp(folder: Path, grid: GridWorld) -> PDDLProblem:
    """A grid over ``folder``'s domain and stream files."""
    return discrete.pddl_problem(folder / "domain.pddl", folder / "stream.pddl", grid)


def discrete_world(name: str) -> GridWorld:
    """The grid of the discrete_tamp domain's problem ``name``."""
    plugin = get_domain(discrete_scene.DOMAIN)
    return discrete_scene.world_of(plugin.check(discrete_scene.problem(name)))


GridWorld = discrete.GridWorld
discrete_replay = discrete.replay
# discrete_tamp's problems, by name (``place-beside``: placed while b1 is down, the domain's
# (not (Unsafe ?p)), whose axiom negates the test-cfree stream's (CFree ?p ?p2), needs the
# test to succeed against b1's pose)
DISCRETE: dict[str, GridWorld] = {name: discrete_world(name) for name in discrete_scene.FAMILIES}


# continuous_tamp's problems (the examples' README), by name: the world of a seed
WORLDS: dict[str, Callable[[int], LineWorld]] = {
    name: (lambda seed, name=name: named_world(name, seed)) for name in scene.FAMILIES
}


def _continuous(name: str) -> Callable[[Path, int], PDDLProblem]:
    return lambda f, seed: continuous_tamp(f, WORLDS[name](seed), seed)


PROBLEMS: dict[str, dict[str, Callable[[Path, int], PDDLProblem]]] = {
    "continuous_tamp": {name: _continuous(name) for name in WORLDS},
    "discrete_tamp": {
        name: (lambda f, seed, g=g: discrete_tamp(f, g)) for name, g in DISCRETE.items()
    },
}
# the replay of a solved problem's plan, where the script has one
REPLAYS: dict[str, Callable[[int, list[Any]], str | None]] = {
    f"continuous_tamp/{name}": (lambda seed, plan, name=name: replay(WORLDS[name](seed), plan))
    for name in WORLDS
}
REPLAYS.update(
    {
        f"discrete_tamp/{name}": (lambda seed, plan, g=g: discrete_replay(g, plan))
        for name, g in DISCRETE.items()
    }
)


def solve_problem(
    name: str, problem: PDDLProblem, time_limit: float, seed: int = 0
) -> dict[str, Any]:
    """One run of LAZY (A*, h_add) on ``problem``; a solved plan is replayed where the script
    has a replay for the problem (``valid``, and ``replay``: what fails)."""
    from lazytamp.planner.pddlstream import PDDLStreamError, solve

    t0, c0 = time.perf_counter(), time.process_time()
    try:
        solution = solve(problem, max_time=time_limit, seed=seed)
    except (PDDLStreamError, PDDLError) as exc:
        return {"problem": name, "seed": seed, "status": "refused", "message": str(exc)}
    result = solution.result
    out: dict[str, Any] = {
        "problem": name,
        "seed": seed,
        "status": result.status if result is not None else "unknown",
        "solved": solution.plan is not None,
        "seconds": round(time.perf_counter() - t0, 3),
        # this process's CPU time: what the wall time is on an idle machine (one thread)
        "cpu_seconds": round(time.process_time() - c0, 3),
        "message": result.message if result is not None else "",
    }
    if solution.plan is not None:
        out["length"] = len(solution.plan)
        out["cost"] = solution.cost
        out["plan"] = [f"{a.name} {' '.join(map(str, a.args))}" for a in solution.plan]
        check = REPLAYS.get("/".join(name.split("/")[-2:]))  # folder/problem
        if check is not None:
            failure = check(seed, [(a.name, a.args) for a in solution.plan])
            out["valid"] = failure is None
            if failure is not None:
                out["replay"] = failure
    if result is not None:
        out["skeletons"] = result.stats.skeletons
        out["stream_evaluations"] = result.stats.stream_evaluations
    return out


def solve_seeds(
    name: str, build: Callable[[int], PDDLProblem], time_limit: float, seeds: int
) -> dict[str, Any]:
    """``solve_problem`` for seeds 0 .. seeds - 1 (samplers and LAZY seeded alike): seed 0's row,
    with the runs of every seed, how many solved (and replayed valid) and their median time."""
    runs = [solve_problem(name, build(seed), time_limit, seed) for seed in range(seeds)]
    out = dict(runs[0])
    ok = [r for r in runs if r.get("solved") and r.get("valid", True)]
    out["seeds"] = seeds
    out["solved_seeds"] = len(ok)
    out["median_seconds"] = round(statistics.median(r.get("seconds", 0.0) for r in runs), 3)
    out["median_cpu_seconds"] = round(statistics.median(r.get("cpu_seconds", 0.0) for r in runs), 3)
    if seeds > 1:
        out["runs"] = [
            {
                k: r[k]
                for k in ("seed", "status", "seconds", "cpu_seconds", "cost", "valid")
                if k in r
            }
            for r in runs
        ]
    return out


def _shown(root: Path) -> str:
    """``root`` as the report names it: relative to the repository's parent folder where it lies
    below it (``../shared/...``), so a committed report names no folder of one machine."""
    if root.resolve() == DEFAULT_ROOT:  # also from a worktree whose ../shared is a link
        return str(Path("..") / "shared" / "benchmarks" / "pddlstream")
    try:
        return str(Path("..") / root.resolve().relative_to(ROOT.parent))
    except ValueError:
        return str(root)


def report(root: Path, time_limit: float, seeds: int = 1) -> dict[str, Any]:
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
            solved.append(
                solve_seeds(
                    f"{row['pair']}/{name}",
                    lambda seed, b=build, f=pair.folder: b(f, seed),
                    time_limit,
                    seeds,
                )
            )
    return {
        "root": _shown(root),
        "settings": {
            "time_limit_s": time_limit,
            "config": "LAZY(A*, h_add)",
            "seeds": list(range(seeds)),
        },
        "pairs": rows,
        "parsed": sum(1 for r in rows if r.get("streams_parse")),
        "total": len(rows),
        "problems": solved,
        # solved (and replayed valid, where there is a replay) in every seed
        "problems_solved": sum(1 for s in solved if s["solved_seeds"] == seeds),
    }


def _outcomes(problem: dict[str, Any]) -> list[tuple[Any, ...]]:
    """What must agree between two planners: per seed, the status, plan cost and validity."""
    return [
        (r.get("status"), r.get("cost"), r.get("valid")) for r in problem.get("runs") or [problem]
    ]


def against_baseline(
    ref: str, root: Path, time_limit: float, seeds: int, repeat: int
) -> dict[str, Any]:
    """This tree's report beside ``ref``'s (``--baseline``), each in ``repeat`` fresh processes
    (alternating), as the section ``baseline`` of the report; ``figures`` is this tree's last."""
    if __package__:
        from bench.checkouts import baseline_tree, script_command
    else:
        from checkouts import baseline_tree, script_command

    marker = "bench/pddlstream_examples.py"
    sides = {"baseline": baseline_tree(ref, marker), "new": ROOT}
    argv = [str(root.resolve()), "--seeds", str(seeds), "--time-limit", str(time_limit)]
    cpu: dict[str, dict[str, list[float]]] = {"baseline": {}, "new": {}}
    outcomes: dict[str, dict[str, list[Any]]] = {"baseline": {}, "new": {}}
    figures: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeat):
            for side, tree in sides.items():
                out = Path(tmp) / f"{side}-{k}.json"
                cmd = script_command(
                    tree, marker, [*argv, "--json", str(out)], ("planner", "domains")
                )
                subprocess.run(cmd, cwd=tree, check=True, capture_output=True)
                got = json.loads(out.read_text())
                if "skipped" in got:
                    raise SystemExit(f"--baseline: {side} skipped: {got['skipped']}")
                for p in got["problems"]:
                    cpu[side].setdefault(p["problem"], []).append(p["median_cpu_seconds"])
                    outcomes[side].setdefault(p["problem"], []).append(_outcomes(p))
                if side == "new":
                    figures = got
    rows = []
    for name, new in cpu["new"].items():
        base = cpu["baseline"].get(name)
        b = statistics.median(base) if base else None
        n = statistics.median(new)
        rows.append(
            {
                "problem": name,
                "baseline_median_cpu_s": b,
                "new_median_cpu_s": n,
                "ratio": round(n / b, 2) if b else None,
                "same_results": outcomes["baseline"].get(name) == outcomes["new"][name],
            }
        )
    sha = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=sides["baseline"], capture_output=True, text=True
    ).stdout.strip()
    figures["baseline"] = {"ref": ref, "commit": sha or None, "repeat": repeat, "rows": rows}
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", nargs="?", type=Path, default=DEFAULT_ROOT)
    parser.add_argument("--json", type=Path, help="write the report here")
    parser.add_argument("--time-limit", type=float, default=20.0, help="per problem (s)")
    parser.add_argument("--seeds", type=int, default=1, help="seeds 0 .. N-1 per problem")
    parser.add_argument("--baseline", help="git revision or checkout to compare CPU times with")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each side with --baseline")
    args = parser.parse_args(argv)
    if args.baseline is not None and args.root.is_dir():
        figures = against_baseline(
            args.baseline, args.root, args.time_limit, args.seeds, args.repeat
        )
    else:
        figures = report(args.root, args.time_limit, args.seeds)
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
            if p.get("valid") is False:
                extra += f", INVALID: {p.get('replay')}"
            print(f"  {p['problem']}: {p['status']}{extra} ({p.get('seconds', 0)} s)", end="")
            if p.get("seeds", 1) > 1:
                print(
                    f"; {p['solved_seeds']}/{p['seeds']} seeds, median {p['median_seconds']} s"
                    f" ({p['median_cpu_seconds']} s CPU)"
                )
            else:
                print()
        for row in figures.get("baseline", {}).get("rows", []):
            same = "same results" if row["same_results"] else "RESULTS DIFFER"
            print(
                f"  {row['problem']}: {row['new_median_cpu_s']} s CPU against"
                f" {row['baseline_median_cpu_s']} s ({row['ratio']}x), {same}"
            )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
