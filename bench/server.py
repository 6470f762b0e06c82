"""Benchmark of the REST server, its run scheduler and the event path.

On 40 small seeded problems (pickplace2d, family "growing"), against a real ``lazytamp serve``
process on a free 127.0.0.1 port:

- runs per minute with 1 and with 2 worker processes (POST /runs of the whole batch until
  GET /batches/{id} says finished; every run in a fresh process forked by the server's
  forkserver, the default; 2 workers with --start-method spawn for comparison);
- the planner's time per run with the database listener (events batched to the server, stored
  in SQLite, relayed live) vs with no listener (``record_events: false``): the same problems
  and seeds, side by side in one batch on a 1-worker server, so both see the same machine
  load; overhead = sum(with) / sum(without) - 1  (target <= 10 %);
- latency from an event's creation (``event.t``, in the worker) to its arrival at an SSE
  client, over every event created after the client subscribed (target median <= 100 ms).

    .venv/bin/python bench/server.py [--problems 40] [--time-limit 10] [--json out.json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import closing, contextmanager
from pathlib import Path
from typing import Any

import httpx

REPO = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with closing(socket.socket()) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _die_with_parent() -> None:
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


@contextmanager
def serve_process(db: Path, *args: str) -> Iterator[tuple[str, int]]:
    """``lazytamp serve --db DB --port P ARGS...`` on a free port, without the token, until it
    answers ``/health``: (its URL, its pid); stopped with SIGINT (killed after 30 s)."""
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if k != "LAZYTAMP_TOKEN"}
    command = ["serve", "--db", str(db), "--port", str(port), *args, "--log-level", "warning"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "lazytamp.server.cli", *command],
        cwd=REPO,
        env=env,
        preexec_fn=_die_with_parent,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(600):
            try:
                if httpx.get(url + "/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        else:
            raise RuntimeError("server did not start")
        yield url, proc.pid
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()


@contextmanager
def serve(
    db: Path, workers: int, runs_per_process: int = 1, start_method: str = "forkserver"
) -> Iterator[str]:
    """A headless server with ``workers`` worker processes: its URL."""
    args = ["--headless", "--workers", str(workers), "--runs-per-process", str(runs_per_process)]
    with serve_process(db, *args, "--start-method", start_method) as (url, _pid):
        yield url


def wait_batch(c: httpx.Client, batch: int, timeout: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s = c.get(f"/batches/{batch}").json()
        if s["finished"]:
            return s
        time.sleep(0.05)
    raise RuntimeError(f"batch {batch} did not finish in {timeout} s")


def batch_runs(c: httpx.Client, batch: int) -> list[dict[str, Any]]:
    return c.get("/runs", params={"batch": batch, "limit": 1000}).json()["runs"]


async def _follow(url: str, run_ids: list[int], latencies: list[float], counts: dict) -> None:
    async with httpx.AsyncClient(base_url=url, timeout=None) as ac:

        async def one(run_id: int) -> None:
            async with ac.stream("GET", f"/runs/{run_id}/events") as r:
                subscribed = time.time()
                kind = None
                async for line in r.aiter_lines():
                    if line.startswith("event: "):
                        kind = line[7:]
                    elif line.startswith("data: ") and kind != "end":
                        now = time.time()
                        t = json.loads(line[6:]).get("t")
                        counts["events"] += 1
                        if t is not None and t > subscribed:
                            latencies.append(now - t)
                    elif line.startswith("data: "):
                        return

        await asyncio.gather(*(one(i) for i in run_ids))


def measure(
    url: str, problems: list[int], configs: list[dict], time_limit: float, follow: bool = False
) -> dict[str, Any]:
    with httpx.Client(base_url=url, timeout=60) as c:
        t0 = time.perf_counter()
        reply = c.post(
            "/runs",
            json={"problems": problems, "configs": configs, "seeds": [0], "time_limit": time_limit},
        ).json()
        latencies: list[float] = []
        counts = {"events": 0}
        if follow:
            asyncio.run(_follow(url, reply["runs"], latencies, counts))
        summary = wait_batch(
            c, reply["batch"], timeout=len(problems) * len(configs) * (time_limit + 30)
        )
        elapsed = time.perf_counter() - t0
        return {
            "summary": summary,
            "elapsed": elapsed,
            "runs": batch_runs(c, reply["batch"]),
            "latencies": latencies,
            "events": counts["events"],
        }


def listener_decomposition(n: int, seed: int, time_limit: float, reps: int = 10) -> dict[str, Any]:
    """In this process, the same solves side by side: no listener; a listener that only keeps
    the events (the planner's own cost of building them); the worker's EventBatcher with the
    pickling the pipe does (here without a pipe: its sender thread pickles each batch, where a
    worker's planner thread writes it to the pipe itself).  Separates the planner's event
    construction from the persistence path proper."""
    import pickle

    from lazytamp.domains.pickplace2d.plugin import PLUGIN
    from lazytamp.domains.solve import solve_document
    from lazytamp.planner.structs import LazyConfig
    from lazytamp.server.worker import EventBatcher

    docs = [d.model_dump(mode="json") for d in PLUGIN.generate("growing", "test", n, seed)]
    solve_document(docs[0], LazyConfig(), seed=0, time_limit=time_limit)  # imports, numba
    total = {"none": 0.0, "keep": 0.0, "batcher": 0.0}
    order = ["none", "keep", "batcher"]
    for rep in range(reps):
        for d in docs:
            for mode in order if rep % 2 == 0 else order[::-1]:
                cb: Any = None
                if mode == "keep":
                    cb = [].append
                elif mode == "batcher":
                    cb = EventBatcher(lambda m: pickle.dumps(m, 5), 1, 0.02, 500)
                t = time.perf_counter()
                solve_document(d, LazyConfig(), seed=0, time_limit=time_limit, on_event=cb)
                total[mode] += time.perf_counter() - t
                if mode == "batcher":
                    cb.close()
    return {
        "seconds": {k: round(v, 4) for k, v in total.items()},
        "event_construction_overhead": round(total["keep"] / total["none"] - 1, 4),
        "listener_overhead": round(total["batcher"] / total["none"] - 1, 4),
        "batcher_over_keep": round(total["batcher"] / total["keep"] - 1, 4),
    }


def make_problems(url: str, n: int, seed: int) -> list[int]:
    with httpx.Client(base_url=url, timeout=120) as c:
        r = c.post(
            "/problems/generate",
            json={
                "family": "growing",
                "split": "test",
                "count": n,
                "seed": seed,
                "domain": "pickplace2d",
            },
        )
        r.raise_for_status()
        return r.json()["ids"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--problems", type=int, default=40)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    out: dict[str, Any] = {
        "problems": args.problems,
        "time_limit": args.time_limit,
        "cpus": os.cpu_count(),
        "runs_per_min": {},
    }
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            with serve(Path(tmp) / f"w{workers}.db", workers) as url:
                ids = make_problems(url, args.problems, args.seed)
                m = measure(url, ids, [{}], args.time_limit, follow=(workers == 1))
                rpm = len(ids) / m["elapsed"] * 60
                out["runs_per_min"][str(workers)] = round(rpm, 1)
                solved = m["summary"]["counts"]["solved"]
                print(
                    f"{workers} worker(s): {len(ids)} runs in {m['elapsed']:.1f} s ="
                    f" {rpm:.1f} runs/min; solved {solved}/{len(ids)}"
                )
                out.setdefault("solved", {})[str(workers)] = solved
                if workers == 1:
                    lat = sorted(m["latencies"])
                    if lat:
                        out["sse_latency_ms_median"] = round(1000 * statistics.median(lat), 2)
                        out["sse_latency_ms_p90"] = round(1000 * lat[int(0.9 * (len(lat) - 1))], 2)
                    out["sse_events_live"] = len(lat)
                    out["sse_events_total"] = m["events"]
                    print(
                        f"SSE: {len(lat)} live events of {m['events']}; latency median"
                        f" {out.get('sse_latency_ms_median')} ms, p90 {out.get('sse_latency_ms_p90')} ms"
                    )
                    # persistence overhead: same problems, with and without the listener
                    m2 = measure(url, ids, [{}, {"record_events": False}], args.time_limit)
                    by = {True: {}, False: {}}
                    for r in m2["runs"]:
                        by[bool(r["config"]["record_events"])][r["problem_id"]] = r
                    both = [
                        p
                        for p in ids
                        if p in by[True]
                        and p in by[False]
                        and by[True][p]["status"] == by[False][p]["status"] == "solved"
                    ]
                    t_on = sum(by[True][p]["planner_seconds"] for p in both)
                    t_off = sum(by[False][p]["planner_seconds"] for p in both)
                    overhead = t_on / t_off - 1 if t_off > 0 else None
                    out["persistence_overhead"] = None if overhead is None else round(overhead, 4)
                    out["planner_seconds_per_run"] = {
                        "listener": round(t_on / max(1, len(both)), 4),
                        "none": round(t_off / max(1, len(both)), 4),
                        "runs": len(both),
                    }
                    print(
                        f"planner time per solved run: listener {t_on / max(1, len(both)):.4f} s,"
                        f" none {t_off / max(1, len(both)):.4f} s over {len(both)} problems:"
                        f" overhead {100 * overhead:.1f} %"
                        if overhead is not None
                        else "no run solved both ways: overhead not measured"
                    )
        with serve(Path(tmp) / "spawn.db", 2, start_method="spawn") as url:
            ids = make_problems(url, args.problems, args.seed)
            m = measure(url, ids, [{}], args.time_limit)
            rpm = len(ids) / m["elapsed"] * 60
            out["runs_per_min_spawn"] = {"2": round(rpm, 1)}
            print(
                f"2 workers, a fresh interpreter per run (--start-method spawn): {rpm:.1f} runs/min"
            )
        with serve(Path(tmp) / "reuse.db", 2, runs_per_process=1000) as url:
            ids = make_problems(url, args.problems, args.seed)
            m = measure(url, ids, [{}], args.time_limit)
            rpm = len(ids) / m["elapsed"] * 60
            out["runs_per_min_reused_processes"] = {"2": round(rpm, 1)}
            print(f"2 workers, processes reused (--runs-per-process 1000): {rpm:.1f} runs/min")
    dec = listener_decomposition(args.problems, args.seed, args.time_limit)
    out["in_process"] = dec
    print(
        "in-process, same solves: the planner building events for a listener that only keeps"
        f" them costs {100 * dec['event_construction_overhead']:.1f} %; the worker's batcher +"
        f" pickling on top of that {100 * dec['batcher_over_keep']:.1f} %"
        f" (total {100 * dec['listener_overhead']:.1f} %)"
    )
    print(json.dumps(out))
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
