"""Benchmark of the live 3D view while a Clutter run streams, against a real ``lazytamp serve``
(a subprocess on a free 127.0.0.1 port, one worker, a temporary database, the 3D view on, and
``--view-metrics``: the view server records what each tick drew, ``GET /view/metrics``).

Rearrangement Clutter test problems (the domain's generator, ``POST /problems/generate``) are
run one at a time, each twice per repetition: with no viser client connected, and with
``--clients`` (5) viser websocket clients (the viser protocol, messages read and dropped: no
rendering) following the run (``/run/ID``).  Each measured run waits in the queue behind a gate
run (an unsolvable problem, no events recorded) until its clients are attached, so that every
event of the run is live; the gate is then cancelled.  Both conditions go through the same
steps; their order alternates (ABBA).  Figures:

- event-to-scene latency: for every event of a watched run, from its creation (``t``, wall
  clock in the worker) to the end of the ``LiveView.flush`` that drew a state including it, per
  tab (median, p90; targets <= 100 ms, <= 250 ms);
- scene updates per second (flushes that drew new events), per tab and in all, over the run;
- CPU seconds per second of run spent in the view: the thread clocks of the view's timer and
  viser's websocket thread, and the server process's CPU with clients minus without;
- the server's RSS before any client connected and with the clients connected (it stays up
  after they leave);
- the run's planner time without vs with clients (same problems and seeds, paired by
  repetition): the ratio of the sums (target: the view costs <= 5 % of planner time, ratio
  <= 1.05), of wall-clock planner time and of the planner thread's CPU time (the worker's
  ``stats.planner_cpu_seconds``: on a loaded machine the wall clock also counts the waits for a
  CPU that other processes cause).

    .venv/bin/python bench/view.py [--problems 3] [--reps 2] [--clients 5] [--json out.json]
    .venv/bin/python bench/view.py --quick   # one problem, one repetition (a smoke test)
"""

from __future__ import annotations

import argparse
import asyncio
import importlib.metadata
import json
import os
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

REPO = Path(__file__).resolve().parents[1]
TARGETS = {
    "latency_ms_median": 100.0,
    "latency_ms_p90": 250.0,
    "planner_ratio": 1.05,
    "planner_cpu_ratio": 1.05,
}
ATTACH_TIMEOUT = 300.0  # s for the clients' tabs to be drawn (each builds its scene)
NO_SAMPLES = {"since": 1 << 60, "ticks_since": 1 << 60}  # counters only
SETTLE = 0.5
POLL = 0.2  # s between the benchmark's own requests (each costs the server CPU time)  # s after a run ends for the view's last ticks


def _repository_on_path() -> None:
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))


@contextmanager
def serve(db: Path) -> Iterator[tuple[str, int]]:
    """``lazytamp serve`` with the 3D view measured: (its URL, its pid)."""
    _repository_on_path()
    from bench.server import serve_process

    with serve_process(db, "--workers", "1", "--view-metrics") as served:
        yield served


def process_cpu(pid: int) -> float:
    """CPU seconds (user + system) of process ``pid`` (its threads; not its children)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def process_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _camera_message() -> bytes:
    """What a browser's viser client sends first: its camera (msgpack, as viser reads it)."""
    import msgspec

    return msgspec.msgpack.encode(
        {
            "type": "ViewerCameraMessage",
            "wxyz": (1.0, 0.0, 0.0, 0.0),
            "position": (1.0, -1.0, 1.0),
            "fov": 1.0,
            "near": 0.01,
            "far": 1000.0,
            "image_height": 720,
            "image_width": 1280,
            "look_at": (0.0, 0.0, 0.0),
            "up_direction": (0.0, 0.0, 1.0),
        }
    )


CAMERA = _camera_message()


class Clients:
    """viser websocket clients on their own event loop thread; each reads and drops what the
    server sends (``received``: messages, bytes)."""

    def __init__(self) -> None:
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        self.received = [0, 0]
        self._tasks: list[Any] = []
        self.protocol = f"viser-v{importlib.metadata.version('viser')}"

    async def _one(self, url: str, ready: asyncio.Event) -> None:
        from websockets.asyncio.client import connect
        from websockets.typing import Subprotocol

        async with connect(
            url, subprotocols=[Subprotocol(self.protocol)], max_size=None, compression=None
        ) as ws:
            await ws.send(CAMERA)  # viser counts a client as connected from its first camera
            async for message in ws:
                ready.set()
                self.received[0] += 1
                self.received[1] += len(message)

    def connect(self, url: str, n: int, timeout: float = 30.0) -> None:
        async def start() -> list[Any]:
            events = [asyncio.Event() for _ in range(n)]
            tasks = [asyncio.ensure_future(self._one(url, e)) for e in events]
            await asyncio.wait_for(asyncio.gather(*(e.wait() for e in events)), timeout)
            return tasks

        self._tasks = asyncio.run_coroutine_threadsafe(start(), self.loop).result(timeout + 5)

    def disconnect(self) -> None:
        async def stop() -> None:
            for t in self._tasks:
                t.cancel()
            await asyncio.gather(*self._tasks, return_exceptions=True)

        asyncio.run_coroutine_threadsafe(stop(), self.loop).result(30)
        self._tasks = []

    def close(self) -> None:
        if self._tasks:
            self.disconnect()
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(5)


def gate_document() -> dict[str, Any]:
    """A problem LAZY cannot solve (its goal region is narrower than the block): the gate run
    that holds the one worker until the measured run's clients are attached."""
    from lazytamp.domains.registry import get_domain

    doc = get_domain("pickplace2d").generate("growing", "test", 1, 0)[0].model_dump(mode="json")
    doc["name"] = "view-bench-gate"
    doc["scene"]["blocks"][0]["width"] = 0.2
    region = doc["scene"]["regions"][-1]
    region["hi"] = region["lo"] + 0.1
    return doc


def wait_status(c: httpx.Client, run: int, done: bool, timeout: float = 120.0) -> dict[str, Any]:
    """The run once it runs (``done`` False) or has ended (``done`` True)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        row = c.get(f"/runs/{run}").json()
        if row["status"] != "queued" and (not done or row["status"] != "running"):
            return dict(row)
        time.sleep(POLL)
    raise RuntimeError(f"run {run} did not {'end' if done else 'start'} in {timeout} s")


def submit(c: httpx.Client, body: dict[str, Any]) -> int:
    r = c.post("/runs", json=body)
    r.raise_for_status()
    (run,) = r.json()["runs"]
    return int(run)


def measure_run(
    c: httpx.Client, ctx: dict[str, Any], problem: int, seed: int, n_clients: int
) -> dict[str, Any]:
    """One measured run of ``problem`` with ``n_clients`` viser clients following it."""
    gate = submit(
        c, {"problem": ctx["gate"], "time_limit": 900, "config": {"record_events": False}}
    )
    wait_status(c, gate, done=False)
    run = submit(c, {"problem": problem, "seed": seed, "time_limit": 60})
    rss_before = process_rss_mb(ctx["pid"])
    attach = time.perf_counter()
    if n_clients:
        ctx["clients"].connect(f"ws://127.0.0.1:{ctx['viser_port']}/run/{run}", n_clients)
        deadline = time.monotonic() + ATTACH_TIMEOUT
        while c.get("/view/metrics", params=NO_SAMPLES).json()["watching"].count(run) < n_clients:
            if time.monotonic() > deadline:
                raise RuntimeError("the clients did not attach to the run")
            time.sleep(POLL)
    attach = time.perf_counter() - attach
    time.sleep(0.3)
    rss_clients = process_rss_mb(ctx["pid"])
    m0 = c.get("/view/metrics", params=NO_SAMPLES).json()
    cpu0 = process_cpu(ctx["pid"])
    if c.get(f"/runs/{run}").json()["status"] != "queued":
        raise RuntimeError(f"run {run} started before its clients were attached")
    c.post(f"/runs/{gate}/cancel").raise_for_status()
    row = wait_status(c, run, done=True)
    time.sleep(SETTLE)
    cpu1 = process_cpu(ctx["pid"])
    since = {"since": m0["samples"], "ticks_since": m0["tick_count"]}
    m1 = c.get("/view/metrics", params=since).json()
    rss_end = process_rss_mb(ctx["pid"])
    if n_clients:
        ctx["clients"].disconnect()
    wall = float(row["wall_seconds"] or 0.0)
    threads = sum(m1["thread_cpu"].values()) - sum(m0["thread_cpu"].values())
    by_thread = {k: round(v - m0["thread_cpu"].get(k, 0.0), 4) for k, v in m1["thread_cpu"].items()}
    return {
        "run": run,
        "problem": problem,
        "clients": n_clients,
        "status": row["status"],
        "planner_seconds": row["planner_seconds"],
        "planner_cpu_seconds": (row.get("stats") or {}).get("planner_cpu_seconds"),
        "wall_seconds": wall,
        "attach_seconds": round(attach, 3),
        "events": m1["events"] - m0["events"],
        "updates": m1["updates"] - m0["updates"],
        "latencies": m1["latencies"],
        "ticks": m1["ticks"],
        "loadavg": os.getloadavg()[0],
        "view_thread_cpu_s": threads,
        "view_thread_cpu_s_by_thread": by_thread,
        "process_cpu_s": cpu1 - cpu0,
        "rss_mb": {"before": rss_before, "clients": rss_clients, "end": rss_end},
    }


def percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    s = sorted(values)
    return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))]


def summarize(runs: list[dict[str, Any]], n_clients: int) -> dict[str, Any]:
    with_c = [r for r in runs if r["clients"]]
    none = [r for r in runs if not r["clients"]]
    lat = [1000 * x for r in with_c for x in r["latencies"]]
    ticks = [1000 * x for r in with_c for x in r["ticks"]]
    wall_c = sum(r["wall_seconds"] for r in with_c)
    wall_n = sum(r["wall_seconds"] for r in none)
    pairs = [
        (a, b)
        for a in none
        for b in with_c
        if (a["problem"], a["rep"]) == (b["problem"], b["rep"])
        and a["status"] == b["status"] == "solved"
    ]
    plan_n = sum(a["planner_seconds"] for a, _ in pairs)
    plan_c = sum(b["planner_seconds"] for _, b in pairs)
    cpu = [(a, b) for a, b in pairs if a["planner_cpu_seconds"] and b["planner_cpu_seconds"]]
    cpu_c = sum(r["process_cpu_s"] for r in with_c) / max(wall_c, 1e-9)
    cpu_n = sum(r["process_cpu_s"] for r in none) / max(wall_n, 1e-9)
    updates = sum(r["updates"] for r in with_c) / max(wall_c, 1e-9)
    view_cpu = sum(r["view_thread_cpu_s"] for r in with_c) / max(wall_c, 1e-9)
    return {
        "latency_ms_median": None if not lat else round(statistics.median(lat), 2),
        "latency_ms_p90": None if not lat else round(percentile(lat, 0.9) or 0.0, 2),
        "latency_ms_p99": None if not lat else round(percentile(lat, 0.99) or 0.0, 2),
        "latency_ms_max": None if not lat else round(max(lat), 2),
        "latency_samples": len(lat),
        "tick_ms_median": None if not ticks else round(statistics.median(ticks), 2),
        "tick_ms_p90": None if not ticks else round(percentile(ticks, 0.9) or 0.0, 2),
        "events_per_s_of_run": round(
            sum(r["events"] for r in with_c) / max(n_clients, 1) / max(wall_c, 1e-9), 1
        ),
        "scene_updates_per_s_total": round(updates, 2),
        "scene_updates_per_s_per_client": round(updates / max(n_clients, 1), 2),
        "view_threads_cpu_s_per_s": round(view_cpu, 4),
        "process_cpu_s_per_s_clients": round(cpu_c, 4),
        "process_cpu_s_per_s_none": round(cpu_n, 4),
        "process_cpu_s_per_s_view": round(cpu_c - cpu_n, 4),
        "rss_mb_none": round(min(r["rss_mb"]["clients"] for r in none), 1) if none else None,
        "rss_mb_clients": round(max(r["rss_mb"]["end"] for r in with_c), 1) if with_c else None,
        "planner_seconds_none": round(plan_n, 4),
        "planner_seconds_clients": round(plan_c, 4),
        "planner_ratio": None if not pairs or plan_n <= 0 else round(plan_c / plan_n, 4),
        "planner_cpu_seconds_none": round(sum(a["planner_cpu_seconds"] for a, _ in cpu), 4),
        "planner_cpu_seconds_clients": round(sum(b["planner_cpu_seconds"] for _, b in cpu), 4),
        "planner_cpu_ratio": None
        if not cpu
        else round(
            sum(b["planner_cpu_seconds"] for _, b in cpu)
            / sum(a["planner_cpu_seconds"] for a, _ in cpu),
            4,
        ),
        "planner_ratio_pairs_median": None
        if not pairs
        else round(
            statistics.median(b["planner_seconds"] / a["planner_seconds"] for a, b in pairs), 4
        ),
        "loadavg_1min_median": round(statistics.median(r["loadavg"] for r in runs), 2),
        "runs_per_condition": len(with_c),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="write the figures here")
    ap.add_argument("--problems", type=int, default=3, help="Clutter test problems")
    ap.add_argument("--reps", type=int, default=2, help="repetitions (each: both conditions)")
    ap.add_argument("--clients", type=int, default=5, help="viser clients of a watched run")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="one problem, one repetition")
    args = ap.parse_args(argv)
    if args.quick:
        args.problems, args.reps = 1, 1
    _repository_on_path()
    out: dict[str, Any] = {
        "problems": args.problems,
        "reps": args.reps,
        "clients": args.clients,
        "cpus": os.cpu_count(),
    }
    runs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp, serve(Path(tmp) / "view.db") as (url, pid):
        clients = Clients()
        try:
            with httpx.Client(base_url=url, timeout=120) as c:
                body = {"family": "clutter", "split": "test", "count": args.problems}
                body["seed"] = args.seed
                r = c.post("/problems/generate", json=body)
                r.raise_for_status()
                problems = r.json()["ids"]
                r = c.post("/problems", json=gate_document())
                r.raise_for_status()
                ctx = {
                    "pid": pid,
                    "gate": r.json()["id"],
                    "clients": clients,
                    "viser_port": c.get("/workbench/config").json()["viser_port"],
                }
                warm = submit(c, {"problem": problems[0], "seed": args.seed, "time_limit": 60})
                wait_status(c, warm, done=True)  # imports and compiled code in the worker
                for rep in range(args.reps):
                    order = (0, args.clients) if rep % 2 == 0 else (args.clients, 0)
                    for problem in problems:
                        for n in order:
                            m = measure_run(c, ctx, problem, args.seed, n)
                            m["rep"] = rep
                            runs.append(m)
                            print(
                                f"problem {problem} clients {n}: {m['status']},"
                                f" planner {m['planner_seconds']:.3f} s, {m['events']} events"
                                f" fed, {m['updates']} updates"
                            )
        finally:
            clients.close()
    out.update(summarize(runs, args.clients))
    for r in runs:
        lat = [1000 * x for x in r.pop("latencies")]
        r.pop("ticks")
        r["latency_ms_median"] = round(statistics.median(lat), 2) if lat else None
        r["latency_ms_p90"] = round(percentile(lat, 0.9) or 0.0, 2) if lat else None
    out["runs"] = runs
    out["targets"] = {k: f"<= {v:g}" for k, v in TARGETS.items()}
    for name, target in TARGETS.items():
        value = out.get(name)
        ok = "not measured" if value is None else ("ok" if value <= target else "MISSED")
        print(f"{name:24s} {value!s:>10s}   target <= {target:g}  {ok}")
    for name in (
        "latency_ms_p99",
        "scene_updates_per_s_per_client",
        "scene_updates_per_s_total",
        "view_threads_cpu_s_per_s",
        "process_cpu_s_per_s_view",
        "rss_mb_none",
        "rss_mb_clients",
    ):
        print(f"{name:32s} {out[name]}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
