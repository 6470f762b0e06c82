"""Benchmark of the REST server under load: latency of the API with many clients and with live
event streams, descriptors over load cycles, and the bytes a run stores.

Against a real ``lazytamp serve`` on a free 127.0.0.1 port with 2 worker processes that run
a Clutter batch (rearrangement family "clutter", test split) all along:

- p50 / p99 latency of ``GET /runs`` (a page of 100) and of ``GET /health`` with 200
  concurrent clients, each sending its requests one after another, without and then with 50
  SSE subscribers attached to the running runs (in a process of their own, so that their
  reading does not slow the load clients' event loop); ratios with / without;
- ``/health`` probed by one client while the 200 clients read ``GET /runs`` (with the 50
  subscribers): what a health check sees on a busy server;
- the server process's open descriptors before and after each of 10 load cycles (300
  parallel ``GET /problems/{id}``, then 11 s idle, longer than the
  request thread pool keeps an idle thread, so its threads come and go);
- the bytes stored per run: in a database of its own (SQLite's ``dbstat``: the pages of the
  events and search-tree tables and their indexes, and the whole file) for one bottleneck run
  without feedback (``{"feedback": false}``: the obvious skeleton keeps failing, so the run
  produces events at the highest rate until its limit) and one Clutter run; and an estimate
  (payload + row bytes) per run of the load phase's Clutter batch.

Targets: ``/health`` p99 <= 200 ms with 50 SSE subscribers, ``GET /runs`` p99 <= 1 s at 200
concurrent clients, descriptors flat over the cycles, <= 50 MB stored per run.  The clients
run on the same machine as the server (their CPU time competes with the server's); the
latency clients are aiohttp's, one keep-alive connection each (``_load``).

    nice -n 10 .venv/bin/python bench/load.py [--quick] [--json bench/results/load.json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import sqlite3
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import aiohttp
import httpx

REPO = Path(__file__).resolve().parents[1]
TARGETS = {
    "health_p99_ms_with_subscribers": 200.0,
    "runs_p99_ms_200_clients": 1000.0,
    "mb_per_run": 50.0,
}
IDLE = 11.0  # s: longer than the request thread pool (anyio) keeps an idle thread


@dataclass
class Settings:
    clients: int = 200
    requests: int = 3  # per client and measurement (600 samples at 200 clients)
    subscribers: int = 50
    cycles: int = 10
    idle: float = IDLE
    clutter_problems: int = 40
    clutter_time_limit: float = 30.0
    storage_time_limit: float = 75.0
    probe_seconds: float = 10.0


QUICK = Settings(
    clients=50,
    requests=3,
    subscribers=10,
    cycles=2,
    idle=IDLE,
    clutter_problems=6,
    clutter_time_limit=10.0,
    storage_time_limit=5.0,
    probe_seconds=2.0,
)


def _repository_on_path() -> None:
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))


@contextmanager
def serve(db: Path, workers: int) -> Iterator[tuple[str, int]]:
    """A headless ``lazytamp serve`` with ``workers`` worker processes: (its URL, its pid)."""
    _repository_on_path()
    from bench.server import serve_process

    with serve_process(db, "--headless", "--workers", str(workers)) as served:
        yield served


def open_fds(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def threads(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("Threads:"):
            return int(line.split()[1])
    return -1


def fd_kinds(pid: int) -> dict[str, int]:
    """Open descriptors by what they are (socket, pipe, the database file, its -wal ...)."""
    kinds: dict[str, int] = {}
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        kind = target.split(":")[0] if ":" in target else Path(target).suffix or target
        kinds[kind] = kinds.get(kind, 0) + 1
    return kinds


def percentiles(samples: list[float]) -> dict[str, Any]:
    """p50 / p99 / max in ms of latencies in s (nearest-rank)."""
    if not samples:
        return {"n": 0, "p50_ms": None, "p99_ms": None, "max_ms": None}
    s = sorted(samples)

    def rank(q: float) -> float:
        return round(1000 * s[min(len(s) - 1, max(0, int(q * len(s) + 0.5) - 1))], 2)

    return {
        "n": len(s),
        "p50_ms": rank(0.50),
        "p99_ms": rank(0.99),
        "max_ms": round(1000 * s[-1], 2),
    }


# ---------------------------------------------------------------------------- load clients
async def _load(
    url: str, path: str, clients: int, requests: int, probe: str | None = None
) -> dict[str, Any]:
    """``clients`` concurrent clients, each sending ``requests`` GETs of ``path`` one after
    another over its own keep-alive connection; with ``probe``, one more client GETs it every
    50 ms while they run.

    The clients are aiohttp's: at 200 connections httpx's pool spends 12-18 ms of CPU per
    request here (about 7 times what the server spends on ``/health``), so with it this
    benchmark measured its own client; aiohttp spends well under 1 ms."""
    latencies: list[float] = []
    probed: list[float] = []
    errors: dict[str, int] = {}
    done = asyncio.Event()
    timeout = aiohttp.ClientTimeout(total=60)

    async def timed(session: aiohttp.ClientSession, target: str, into: list[float]) -> None:
        t = time.perf_counter()
        try:
            async with session.get(url + target) as r:
                await r.read()
                if r.status != 200:
                    errors[str(r.status)] = errors.get(str(r.status), 0) + 1
        except (TimeoutError, aiohttp.ClientError) as exc:
            errors[type(exc).__name__] = errors.get(type(exc).__name__, 0) + 1
        into.append(time.perf_counter() - t)

    async def client() -> None:
        connector = aiohttp.TCPConnector(limit=1)
        async with aiohttp.ClientSession(connector=connector, timeout=timeout) as session:
            for _ in range(requests):
                await timed(session, path, latencies)

    async def prober() -> None:
        assert probe is not None
        async with aiohttp.ClientSession(timeout=timeout) as session:
            while not done.is_set():
                await timed(session, probe, probed)
                await asyncio.sleep(0.05)

    t0 = time.perf_counter()
    probe_task = asyncio.create_task(prober()) if probe else None
    await asyncio.gather(*(client() for _ in range(clients)))
    elapsed = time.perf_counter() - t0
    done.set()
    if probe_task is not None:
        await probe_task
    out = {
        "path": path,
        "clients": clients,
        **percentiles(latencies),
        "requests_per_s": round(len(latencies) / elapsed, 1),
        "errors": errors,
    }
    if probe:
        out["probe"] = {"path": probe, **percentiles(probed)}
    return out


def load(url: str, path: str, clients: int, requests: int, probe: str | None = None) -> dict:
    return asyncio.run(_load(url, path, clients, requests, probe))


# ---------------------------------------------------------------------------- SSE subscribers
async def _subscribe(url: str, n: int, stop: Any, stats: Any) -> None:
    """``n`` SSE subscribers, each on a running run (spread over the running ones) from its
    first event, reading everything; on the run's end, on to another running run."""
    async with httpx.AsyncClient(
        base_url=url,
        timeout=httpx.Timeout(60, read=None),
        limits=httpx.Limits(max_connections=n + 5),
    ) as ac:

        async def running() -> list[int]:
            r = await ac.get("/runs", params={"status": "running", "limit": 50})
            return [run["id"] for run in r.json()["runs"]] if r.status_code == 200 else []

        async def one(i: int) -> None:
            while not stop.is_set():
                ids = await running()
                if not ids:
                    await asyncio.sleep(0.2)
                    continue
                run_id = ids[i % len(ids)]
                async with ac.stream("GET", f"/runs/{run_id}/events") as r:
                    if r.status_code != 200:
                        with stats.get_lock():
                            stats[2] += 1
                        await asyncio.sleep(0.5)
                        continue
                    with stats.get_lock():
                        stats[0] += 1
                    tail = b""
                    async for chunk in r.aiter_bytes():
                        seen = tail + chunk
                        with stats.get_lock():
                            stats[1] += seen.count(b"\nevent: ") - tail.count(b"\nevent: ")
                            stats[3] += len(chunk)
                        if b"event: end" in seen or stop.is_set():
                            break
                        tail = seen[-16:]

        async def watch() -> None:
            while not stop.is_set():
                await asyncio.sleep(0.1)

        tasks = [asyncio.create_task(one(i)) for i in range(n)]
        await watch()
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)


def _subscriber_process(url: str, n: int, stop: Any, stats: Any) -> None:
    asyncio.run(_subscribe(url, n, stop, stats))


@contextmanager
def subscribers(url: str, n: int, attached: Callable[[], int]) -> Iterator[Any]:
    """``n`` SSE subscribers in a process of their own, until the block ends; yields their
    counters (streams opened, events, refusals, bytes) once ``attached()`` reaches ``n``."""
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    stats = ctx.Array("q", 4)
    proc = ctx.Process(target=_subscriber_process, args=(url, n, stop, stats), daemon=True)
    proc.start()
    try:
        deadline = time.monotonic() + 30
        while attached() < n and time.monotonic() < deadline:
            time.sleep(0.2)
        yield stats
    finally:
        stop.set()
        proc.join(30)
        if proc.is_alive():
            proc.kill()


def subscriber_stats(stats: Any) -> dict[str, int]:
    return {"streams": stats[0], "events": stats[1], "refused": stats[2], "bytes": stats[3]}


# ---------------------------------------------------------------------------- scenarios
def generate(c: httpx.Client, domain: str, family: str, count: int, seed: int = 0) -> list[int]:
    r = c.post(
        "/problems/generate",
        json={"domain": domain, "family": family, "split": "test", "count": count, "seed": seed},
    )
    r.raise_for_status()
    return r.json()["ids"]


def submit(c: httpx.Client, problems: list[int], config: dict, time_limit: float) -> dict:
    r = c.post("/runs", json={"problems": problems, "config": config, "time_limit": time_limit})
    r.raise_for_status()
    return r.json()


class KeepBusy:
    """Keeps the workers busy: a new Clutter batch whenever the queue runs low."""

    def __init__(self, url: str, problems: list[int], time_limit: float) -> None:
        self.url, self.problems, self.time_limit = url, problems, time_limit
        self.batches: list[int] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def __enter__(self) -> KeepBusy:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(10)

    def _loop(self) -> None:
        with httpx.Client(base_url=self.url, timeout=60) as c:
            while not self._stop.is_set():
                try:
                    r = c.get("/runs", params={"status": "queued", "limit": 1})
                    if r.json()["total"] < 4:
                        self.batches.append(submit(c, self.problems, {}, self.time_limit)["batch"])
                except httpx.HTTPError as exc:  # a slow reply under load: try again
                    print(f"keeping the workers busy: {type(exc).__name__}: {exc}", flush=True)
                self._stop.wait(1.0)


async def _probe(url: str, path: str, seconds: float) -> dict[str, Any]:
    """One client alone, a GET of ``path`` every 50 ms for ``seconds``."""
    samples: list[float] = []
    async with aiohttp.ClientSession(timeout=aiohttp.ClientTimeout(total=60)) as session:
        t_end = time.perf_counter() + seconds
        while time.perf_counter() < t_end:
            t = time.perf_counter()
            async with session.get(url + path) as r:
                await r.read()
            samples.append(time.perf_counter() - t)
            await asyncio.sleep(0.05)
    return {"path": path, **percentiles(samples)}


def measure_latency(url: str, pid: int, s: Settings) -> dict[str, Any]:
    """The four measurements of one scenario."""
    return {
        "health_alone": asyncio.run(_probe(url, "/health", s.probe_seconds)),
        "runs": load(url, "/runs", s.clients, s.requests),
        "health": load(url, "/health", s.clients, s.requests),
        "health_probe_during_runs_load": load(url, "/runs", s.clients, s.requests, probe="/health")[
            "probe"
        ],
        "server_threads": threads(pid),
        "running_runs": httpx.get(url + "/runs", params={"status": "running"}, timeout=60).json()[
            "total"
        ],
    }


def summary_line(label: str, res: dict[str, Any]) -> str:
    return (
        f"{label}: /health alone p50 {res['health_alone']['p50_ms']} p99"
        f" {res['health_alone']['p99_ms']} ms; {res['runs']['clients']} clients:"
        f" GET /runs p50 {res['runs']['p50_ms']} p99 {res['runs']['p99_ms']} ms,"
        f" /health p50 {res['health']['p50_ms']} p99 {res['health']['p99_ms']} ms;"
        f" /health probed during the /runs load p99"
        f" {res['health_probe_during_runs_load']['p99_ms']} ms"
    )


def latency_scenarios(url: str, pid: int, s: Settings) -> dict[str, Any]:
    """Without and with the SSE subscribers, while the Clutter batch runs; their ratios."""
    out: dict[str, Any] = {}

    def attached() -> int:
        return int(httpx.get(url + "/health", timeout=30).json()["scheduler"]["subscribers"])

    for label, n in (("without_subscribers", 0), ("with_subscribers", s.subscribers)):
        with ExitStack() as stack:
            stats = stack.enter_context(subscribers(url, n, attached)) if n else None
            res = measure_latency(url, pid, s)
            res["subscribers_attached"] = attached() if n else 0
            if stats is not None:
                res["subscribers"] = subscriber_stats(stats)
        out[label] = res
        print(summary_line(label, res), flush=True)
    w, wo = out["with_subscribers"], out["without_subscribers"]
    out["ratios_with_over_without"] = {
        f"{k}_{q}": round(w[k][q] / wo[k][q], 3) if wo[k][q] else None
        for k in ("health_alone", "runs", "health", "health_probe_during_runs_load")
        for q in ("p50_ms", "p99_ms")
    }
    return out


async def _cycle(url: str, problems: list[int]) -> dict[str, int]:
    """300 parallel ``GET /problems/{id}``: the replies by status (or error)."""
    errors: dict[str, int] = {}
    limits = httpx.Limits(max_connections=350, max_keepalive_connections=0)
    async with httpx.AsyncClient(base_url=url, timeout=60, limits=limits) as ac:

        async def get(path: str) -> None:
            try:
                r = await ac.get(path)
                key = str(r.status_code)
            except httpx.HTTPError as exc:
                key = type(exc).__name__
            errors[key] = errors.get(key, 0) + 1

        await asyncio.gather(*(get(f"/problems/{problems[i % len(problems)]}") for i in range(300)))
    return errors


def descriptor_cycles(url: str, pid: int, problems: list[int], s: Settings) -> dict[str, Any]:
    """Server descriptors before and after each cycle (taken after the idle pause and one
    request, which retires the idle pool threads); "before" after the same pause."""
    time.sleep(s.idle)
    httpx.get(url + "/health", timeout=30)
    time.sleep(0.3)
    before = {"fds": open_fds(pid), "threads": threads(pid), "kinds": fd_kinds(pid)}
    after: list[int] = []
    store: list[int] = []
    thread_counts: list[int] = []
    replies: dict[str, int] = {}
    for i in range(s.cycles):
        for k, v in asyncio.run(_cycle(url, problems)).items():
            replies[k] = replies.get(k, 0) + v
        time.sleep(s.idle)
        httpx.get(url + "/health", timeout=30)
        time.sleep(0.3)
        after.append(open_fds(pid))
        store.append(_store_fds(pid))
        thread_counts.append(threads(pid))
        print(f"cycle {i + 1}: {after[-1]} descriptors, {thread_counts[-1]} threads", flush=True)
    out = {
        "before": before,
        "after_each_cycle": after,
        "threads_after_each_cycle": thread_counts,
        "after_kinds": fd_kinds(pid),
        "replies": replies,
        "growth_first_to_last_cycle": after[-1] - after[0],
        "growth_from_before": after[-1] - before["fds"],
        "store_fds_each_cycle": store,
    }
    # A leak grows every cycle; the count also holds the pipes of the worker processes, which
    # come and go with the batch's runs (a fresh process per run: +3 while one starts), so
    # flat is: the fewest over the last three cycles no more than the first cycle's + 2, and
    # the same of the store's own descriptors (file, -wal, -shm) against the first cycle's.
    out["flat"] = min(after[-3:]) <= after[0] + 2 and min(store[-3:]) <= store[0]
    return out


def _store_fds(pid: int) -> int:
    kinds = fd_kinds(pid)
    return sum(kinds.get(k, 0) for k in (".db", ".db-wal", ".db-shm"))


# ---------------------------------------------------------------------------- storage
def stored_bytes(db: Path) -> dict[str, Any]:
    """Pages of each table and index (dbstat) and the file, after a checkpoint."""
    conn = sqlite3.connect(str(db))
    try:
        conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        names = dict(
            conn.execute(
                "SELECT name, tbl_name FROM sqlite_master WHERE type IN ('table', 'index')"
            )
        )
        pages: dict[str, int] = {}
        for name, size in conn.execute("SELECT name, sum(pgsize) FROM dbstat GROUP BY name"):
            table = names.get(name, name)
            pages[table] = pages.get(table, 0) + int(size)
        runs = [
            dict(zip(("id", "status", "planner_seconds", "message", "events"), r, strict=True))
            for r in conn.execute(
                "SELECT id, status, planner_seconds, message,"
                " (SELECT count(*) FROM events e WHERE e.run_id = runs.id) FROM runs"
            )
        ]
        kinds = dict(
            conn.execute(
                "SELECT kind, count(*) FROM events GROUP BY kind ORDER BY count(*) DESC LIMIT 8"
            )
        )
    finally:
        conn.close()
    return {
        "file_bytes": db.stat().st_size,
        "table_bytes": dict(sorted(pages.items(), key=lambda kv: -kv[1])),
        "runs": runs,
        "top_event_kinds": kinds,
    }


def estimated_run_bytes(db: Path, batches: list[int]) -> dict[str, Any]:
    """Per ended run of the batches: its events' payload and kind bytes plus 20 per row (t,
    the key, record header and cell overhead), as a rough size (search-tree rows not
    counted)."""
    conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        marks = ",".join("?" * len(batches))
        rows = conn.execute(
            "SELECT e.run_id, sum(length(e.payload) + length(e.kind) + 20), count(*)"
            " FROM events e JOIN runs r ON r.id = e.run_id"
            f" WHERE r.batch_id IN ({marks}) AND r.status NOT IN ('queued', 'running')"
            " GROUP BY e.run_id",
            batches,
        ).fetchall()
    finally:
        conn.close()
    sizes = sorted(r[1] for r in rows)
    events = sorted(r[2] for r in rows)
    return {
        "runs": len(sizes),
        "median_bytes": statistics.median(sizes) if sizes else None,
        "max_bytes": sizes[-1] if sizes else None,
        "median_events": statistics.median(events) if events else None,
        "max_events": events[-1] if events else None,
    }


def run_alone(db: Path, domain: str, family: str, index: int, config: dict, limit: float) -> dict:
    """One run in a database of its own (a 1-worker server); its storage once it ended."""
    with serve(db, 1) as (url, _pid), httpx.Client(base_url=url, timeout=60) as c:
        problem = generate(c, domain, family, index + 1)[index]
        run = submit(c, [problem], config, limit)["runs"][0]
        deadline = time.monotonic() + limit + 60
        while c.get(f"/runs/{run}").json()["status"] in ("queued", "running"):
            if time.monotonic() > deadline:
                raise RuntimeError(f"run {run} did not end")
            time.sleep(0.5)
    out = stored_bytes(db)
    per_run = sum(out["table_bytes"].get(t, 0) for t in ("events", "nodes", "phi_run"))
    out["run_bytes"] = per_run
    out["mb_per_run"] = round(per_run / 1e6, 3)
    return out


def storage(tmp: Path, s: Settings) -> dict[str, Any]:
    """The bottleneck run without feedback and a Clutter run, each alone, side by side."""
    results: dict[str, Any] = {}
    jobs = {
        "bottleneck_no_feedback": ("bottleneck", "bottleneck", 0, {"feedback": False}),
        # clutter-test-0007 (seed 0): unsolved within 90 s in bench/families.py, so it
        # searches and refines until its limit, like the bottleneck run
        "clutter": ("rearrangement", "clutter", 7, {}),
    }

    def one(name: str) -> None:
        domain, family, index, config = jobs[name]
        results[name] = run_alone(
            tmp / f"{name}.db", domain, family, index, config, s.storage_time_limit
        )

    threads_ = [threading.Thread(target=one, args=(n,)) for n in jobs]
    for t in threads_:
        t.start()
    for t in threads_:
        t.join()
    for name in jobs:
        if name not in results:
            raise RuntimeError(f"storage run {name} failed")
        r = results[name]
        print(
            f"{name}: {r['runs'][0]['events']} events, {r['mb_per_run']} MB stored"
            f" (events + tree + Φ pages), file {r['file_bytes'] / 1e6:.1f} MB;"
            f" {r['runs'][0]['status']}",
            flush=True,
        )
    return results


# ---------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a short smoke run (fewer of all)")
    ap.add_argument(
        "--storage-only", action="store_true", help="only the stored bytes per run (two runs)"
    )
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    s = QUICK if args.quick else Settings()
    out: dict[str, Any] = {
        "quick": args.quick,
        "settings": vars(s),
        "cpus": os.cpu_count(),
        "load_average_at_start": [round(x, 2) for x in os.getloadavg()],
    }
    t0 = time.monotonic()
    if args.storage_only:
        with tempfile.TemporaryDirectory() as tmp_name:
            out["storage"] = storage(Path(tmp_name), s)
        worst = max(r["mb_per_run"] for r in out["storage"].values())
        out["targets"] = {
            "mb_per_run": {"target": TARGETS["mb_per_run"], "value": worst, "met": worst <= 50}
        }
        print(f"target mb_per_run: {json.dumps(out['targets']['mb_per_run'])}")
        out["seconds"] = round(time.monotonic() - t0, 1)
        if args.json:
            args.json.write_text(json.dumps(out, indent=2) + "\n")
        return 0
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        db = tmp / "load.db"
        with serve(db, 2) as (url, pid), httpx.Client(base_url=url, timeout=120) as c:
            clutter = generate(c, "rearrangement", "clutter", s.clutter_problems)
            out["idle_server"] = measure_latency(url, pid, s)
            print(summary_line("idle server (no runs, no subscribers)", out["idle_server"]))
            with KeepBusy(url, clutter, s.clutter_time_limit) as busy:
                while c.get("/runs", params={"status": "running"}).json()["total"] < 2:
                    time.sleep(0.2)
                out["latency"] = latency_scenarios(url, pid, s)
                out["descriptors"] = descriptor_cycles(url, pid, clutter, s)
            for run in c.get("/runs", params={"status": "queued", "limit": 1000}).json()["runs"]:
                c.post(f"/runs/{run['id']}/cancel")
            out["clutter_batch_runs"] = estimated_run_bytes(db, busy.batches)
        out["storage"] = storage(tmp, s)
    lat = out["latency"]
    worst_mb = max(r["mb_per_run"] for r in out["storage"].values())
    w, wo = lat["with_subscribers"], lat["without_subscribers"]
    out["targets"] = {
        "health_p99_ms_with_subscribers": {
            "target": TARGETS["health_p99_ms_with_subscribers"],
            "value": w["health_alone"]["p99_ms"],
            "also": {
                "200_clients_on_health": w["health"]["p99_ms"],
                "probe_during_200_clients_on_runs": w["health_probe_during_runs_load"]["p99_ms"],
            },
        },
        "runs_p99_ms_200_clients": {
            "target": TARGETS["runs_p99_ms_200_clients"],
            "value": wo["runs"]["p99_ms"],
            "also": {"with_subscribers": w["runs"]["p99_ms"]},
        },
        "descriptors_flat": {"value": out["descriptors"]["flat"]},
        "mb_per_run": {"target": TARGETS["mb_per_run"], "value": worst_mb},
    }
    for name, t in out["targets"].items():
        if "target" in t:
            t["met"] = t["value"] is not None and t["value"] <= t["target"]
        else:
            t["met"] = bool(t["value"])
        print(f"target {name}: {json.dumps(t)}")
    out["seconds"] = round(time.monotonic() - t0, 1)
    out["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
