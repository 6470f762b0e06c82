"""Benchmark: the Ray executor against local processes on the same evaluation runs.

The paper's evaluation (Section "Experimental Results") done two ways on this machine, side by
side on the same runs (problems, configuration ``lazy-hadd``, seeds, time limit): the local
executor (``--workers`` processes) and the Ray executor on a private Ray cluster of
``--workers`` CPUs (a head with token authentication inside a private network namespace:
tests/ray_namespace.py).  Reported: runs/min both ways and their ratio, with the Ray executor's
first pass (its worker processes import the planner on their first run) and a second pass on
the same warm workers; whether every run's result (status, expansions, skeletons, stream
evaluations, validation) is the same; the time from submitting a run to the server
(``lazytamp serve --executor ray``) to its first event on the SSE stream, beside the local
server's; and a two-node cluster on this machine (a head and a second ``ray start --address``,
one CPU each, in one namespace) doing runs on both nodes (runs per node).

    nice -n 10 .venv/bin/python bench/evaluate.py --json bench/results/evaluate.json

Needs root (private namespaces) and the ray extra.  Phases run inside the namespace are this
script again with ``--phase``.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as a script: bench.server and tests need the root
    sys.path.insert(0, str(REPO))

SAME = ("status", "expansions", "skeletons", "stream_evaluations", "validated")


def _tasks(args: argparse.Namespace, out: Path) -> list[Any]:
    """The runs: ``--count`` test problems of each family x ``--seeds`` seeds, lazy-hadd."""
    from lazytamp.server.commands.evaluate import family_problems, parse_configuration, plugin_for
    from lazytamp.server.evaluation.runs import RunTask

    config = parse_configuration("lazy-hadd")
    ns = argparse.Namespace(
        out=out, count=args.count, split="test", problem_seed=0, quiet=True, time_limit=args.limit
    )
    known: dict[str, Any] = {}
    problems = [
        p for f in args.families for p in family_problems(plugin_for(f, None), f, ns, known)
    ]
    return [
        RunTask(
            p.family, p.name, p.size, config.name, config.config_json, s, args.limit, str(p.path)
        )
        for p in problems
        for s in range(args.seeds)
    ]


def _timed(executor: Any, tasks: list[Any]) -> tuple[dict[str, Any], dict[tuple, Any]]:
    t0 = time.perf_counter()
    rows = {r.key: r for r in executor.run(tasks)}
    seconds = time.perf_counter() - t0
    solved = sum(r.solved for r in rows.values())
    figures = {
        "runs": len(rows),
        "solved": solved,
        "seconds": round(seconds, 2),
        "runs_per_min": round(60 * len(rows) / seconds, 1),
        "planner_seconds": round(sum(r.planner_seconds for r in rows.values()), 2),
    }
    return figures, rows


def _differing(passes: dict[str, dict[tuple, Any]]) -> dict[str, Any]:
    """The runs whose results differ between the passes: each pass's (status, expansions,
    skeletons, planner seconds); and how many differ among the runs that every pass finished
    before its time limit (a run near the limit may end either way on a loaded machine)."""
    first = next(iter(passes.values()))
    out: dict[str, Any] = {}
    within = 0
    for key in first:
        rows = [rows.get(key) for rows in passes.values()]
        if all(r is not None for r in rows) and all(
            getattr(r, c) == getattr(rows[0], c) for r in rows for c in SAME
        ):
            continue
        out["/".join(map(str, key))] = {
            name: None
            if r is None
            else [r.status, r.expansions, r.skeletons, round(r.planner_seconds, 2)]
            for name, r in zip(passes, rows, strict=True)
        }
        if all(r is not None and r.status != "deadline" for r in rows):
            within += 1
    return {"runs": out, "among_runs_within_the_limit": within}


def _first_event(url: str, problem: int, limit: float) -> float:
    """Seconds from submitting a run to its first event on the SSE stream (the run is then
    left to finish, so that the next one finds the worker processes as a steady queue does)."""
    import httpx

    with httpx.Client(base_url=url, timeout=60) as c:
        t0 = time.perf_counter()
        run = c.post("/runs", json={"problem": problem, "time_limit": limit}).json()["runs"][0]
        with httpx.stream("GET", f"{url}/runs/{run}/events", timeout=60) as r:
            for line in r.iter_lines():
                if line.startswith("id: "):
                    seconds = time.perf_counter() - t0
                    break
            else:
                raise RuntimeError("the run's stream ended without an event")
        while c.get(f"/runs/{run}").json()["status"] in ("queued", "running"):
            time.sleep(0.05)
    return seconds


def _wait_ready(url: str, workers: int, limit: float = 300.0) -> float:
    """Seconds until the server's ``/health`` counts ``workers`` ready workers (a local worker
    process after its imports, a Ray worker after the cluster's warm-up tasks)."""
    import httpx

    t0 = time.perf_counter()
    while time.perf_counter() - t0 < limit:
        status = httpx.get(f"{url}/health", timeout=30).json().get("scheduler", {})
        if status.get("ready", 0) >= workers:
            return time.perf_counter() - t0
        time.sleep(0.1)
    raise RuntimeError(f"the server's {workers} workers were not ready after {limit:.0f} s")


def _server_first_events(args: argparse.Namespace, tmp: Path, tasks: list[Any]) -> dict[str, Any]:
    """Submit-to-first-event, ``--first-event-runs`` runs one after the other on each server
    (local, Ray), the first ``--settle`` seconds after the server's workers were all ready."""
    import httpx

    from bench.server import serve_process

    document = json.loads(Path(tasks[0].document).read_text())
    out: dict[str, Any] = {}
    address = os.environ["RAY_ADDRESS"]
    for name, extra in (
        ("local", []),
        ("ray", ["--executor", "ray", "--ray-address", address]),
    ):
        db = tmp / f"first-event-{name}.db"
        serve = ["--headless", "--workers", str(args.workers), *extra]
        with serve_process(db, *serve) as (url, _pid):
            ready_s = _wait_ready(url, args.workers)
            time.sleep(args.settle)  # as a server started a while ago
            problem = httpx.post(f"{url}/problems", json=document, timeout=30).json()["id"]
            times = [_first_event(url, problem, args.limit) for _ in range(args.first_event_runs)]
        out[name] = {
            "workers_ready_after_s": round(ready_s, 3),
            "first_s": round(times[0], 3),
            "median_s": round(statistics.median(times), 3),
            "max_s": round(max(times), 3),
            "runs": len(times),
        }
    return out


def _load_tasks(args: argparse.Namespace) -> list[Any]:
    tasks: list[Any] = pickle.loads(args.tasks.read_bytes())
    return tasks


def phase_single(args: argparse.Namespace) -> dict[str, Any]:
    """In the namespace with a ``--workers``-CPU head: local vs Ray, then first events."""
    from lazytamp.server.evaluation.executor import LocalExecutor
    from lazytamp.server.evaluation.ray_executor import RayExecutor

    tmp = args.tasks.parent
    tasks = _load_tasks(args)
    preload = ["lazytamp.server.models", "lazytamp.planner.lazy.skeleton"]
    local, local_rows = _timed(LocalExecutor(workers=args.workers, preload=preload), tasks)
    ray_executor = RayExecutor(workers=args.workers, address=os.environ["RAY_ADDRESS"])
    cold, cold_rows = _timed(ray_executor, tasks)
    warm, warm_rows = _timed(ray_executor, tasks)
    result: dict[str, Any] = {
        "runs": len(tasks),
        "local": local,
        "ray_first_pass": cold,
        "ray_warm": warm,
        "ratio_ray_first_pass_to_local": round(cold["runs_per_min"] / local["runs_per_min"], 3),
        "ratio_ray_warm_to_local": round(warm["runs_per_min"] / local["runs_per_min"], 3),
        "differing_results": _differing(
            {"local": local_rows, "ray_first_pass": cold_rows, "ray_warm": warm_rows}
        ),
    }
    result["first_event"] = _server_first_events(args, tmp, tasks)
    return result


def phase_two_nodes(args: argparse.Namespace) -> dict[str, Any]:
    """In the namespace with a head and a second node of one CPU each: runs on both."""
    from lazytamp.server.evaluation.ray_executor import RayExecutor
    from lazytamp.server.ray_cluster import connect

    ray = connect(os.environ["RAY_ADDRESS"])
    nodes = [n for n in ray.nodes() if n.get("Alive")]
    tasks = _load_tasks(args)[: args.two_node_runs]
    executor = RayExecutor(address=os.environ["RAY_ADDRESS"])
    figures, _ = _timed(executor, tasks)
    per_node = sorted(executor.nodes.values(), reverse=True)
    return {
        "nodes": len(nodes),
        "cpus": executor.workers,
        **figures,
        "runs_per_node": per_node,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="+", default=["random"])
    parser.add_argument("--count", type=int, default=10, help="problems per family")
    parser.add_argument("--seeds", type=int, default=4, help="seeds 0..N-1 per problem")
    parser.add_argument("--limit", type=float, default=30.0, help="time limit per run (s)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--first-event-runs", type=int, default=5)
    parser.add_argument("--two-node-runs", type=int, default=20)
    parser.add_argument(
        "--settle", type=float, default=10.0, help="s between a server's start and its first run"
    )
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--phase", choices=["single", "two-nodes"], default=None)
    parser.add_argument("--tasks", type=Path, default=None, help="(--phase) the runs, pickled")
    args = parser.parse_args(argv)
    if args.phase is not None:  # inside the namespace
        found = phase_single(args) if args.phase == "single" else phase_two_nodes(args)
        Path(os.environ["RESULT"]).write_text(json.dumps(found))
        return 0

    from tests.ray_namespace import namespace_problem, run_in_cluster

    problem = namespace_problem()
    if problem is not None:
        print(f"bench/evaluate.py: {problem}", file=sys.stderr)
        return 2
    options = [
        *("--families", *args.families),
        *("--count", str(args.count), "--seeds", str(args.seeds), "--limit", str(args.limit)),
        *("--workers", str(args.workers), "--first-event-runs", str(args.first_event_runs)),
        *("--two-node-runs", str(args.two_node_runs), "--settle", str(args.settle)),
    ]
    t0 = time.perf_counter()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-evaluate-") as name:
        tmp = Path(name)
        tasks = tmp / "tasks.pickle"
        tasks.write_bytes(pickle.dumps(_tasks(args, tmp)))
        script = [sys.executable, str(Path(__file__).resolve()), *options, "--tasks", str(tasks)]
        single = run_in_cluster(
            [*script, "--phase", "single"], tmp / "single", cpus=args.workers, timeout=900
        )
        two = run_in_cluster([*script, "--phase", "two-nodes"], tmp / "two", nodes=2, timeout=600)
    result = {
        "what": "lazy-hadd on the test problems of the families, the same runs both ways",
        "families": args.families,
        "problems_per_family": args.count,
        "seeds": args.seeds,
        "time_limit": args.limit,
        "workers": args.workers,
        **single,
        "two_nodes": two,
        "seconds": round(time.perf_counter() - t0, 1),
        "machine": f"{os.cpu_count()} CPUs, shared; load average {load:.1f} at the start,"
        f" {os.getloadavg()[0]:.1f} at the end",
    }
    text = json.dumps(result, indent=1)
    print(text)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
