"""Soak test: a real ``lazytamp serve`` process (2 workers, a fresh forked worker per run)
runs small pickplace2d runs, submitted in batches of 100 through ``POST /runs``, while 20 SSE
clients per batch follow runs' event streams and leave (some read to the end, some leave after
the first events, mid-stream, some right after the headers), 4 client threads read the API
all along and 60 more send a request at the same instant.  After a warm-up batch, the server's
open descriptors, threads and RSS, those of the processes it keeps (the forkserver, the
resource tracker) and its child processes are measured after the first 100 of 300 runs and
after the last 100: they must stay flat.

After each measured batch the server is left idle for longer than the request thread pool
keeps an idle thread (anyio retires one after 10 s), so the pool's threads come and go as in a
long-lived server: a read connection (two descriptors: the file and its ``-wal``) that
outlived its thread shows as growth.  The figures are taken at the same quiet point of both
batches: every run ended, every stream closed, the idle pause over and one request made
(which retires the idle threads).

Why the burst and the warm-up: SQLite keeps the descriptor of a closed connection's database
file open while another connection of the process holds a lock on the file (the server's
always does), and reuses it for the next connection: the descriptors settle at the pool's
high-water mark, which the burst (more requests at once than anyio's 40 threads) reaches in
every batch.  The RSS settles over the first 200 runs or so (the threads' malloc arenas,
SQLite's page caches filling as the file grows: about +12 % from run 100 to run 300 without
a warm-up, then +4 % over 300 more runs); the warm-up batch takes the first part of that.

Tolerances: RSS within 10 %.  Descriptors and threads as counts (10 % of ~60 descriptors is
about the noise of a pool thread retired a moment earlier or later): at most 6 more
descriptors (three read connections) and 4 more threads after the last 100 runs than after the
first 100.  A leak of one descriptor per 100 runs, or of the read connections of the retired
pool threads (about 40 a batch, two descriptors each), exceeds that.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import pytest

from bench.load import fd_kinds
from tests.server.conftest import free_port, server_process

pytestmark = [
    pytest.mark.timeout(300),
    pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc (Linux)"),
]

WARMUP = 1  # batches of 100 runs before the first measurement
ROUNDS = 3  # measured batches: after the first and the last
PROBLEMS = 20  # x 5 seeds = 100 runs per round
SEEDS = list(range(5))
SSE_CLIENTS = 20  # per round
READERS = 4  # API clients reading all through a batch
BURST = 60  # clients that send a slow request at the same instant, once per round
IDLE = 11.0  # s: longer than anyio keeps an idle worker thread (10 s)
RSS_TOLERANCE = 0.10
FD_ALLOWANCE = 6
THREAD_ALLOWANCE = 4


def proc_status(pid: int) -> dict[str, Any]:
    """Open descriptors (and what they are), threads and RSS (bytes) of a process, from /proc."""
    fields = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        fields[key] = value.split()
    kinds = fd_kinds(pid)
    return {
        "fds": sum(kinds.values()),
        "fd_kinds": kinds,
        "threads": int(fields["Threads"][0]),
        "rss": int(fields["VmRSS"][0]) * 1024,
    }


def children(pid: int) -> list[tuple[int, str, str]]:
    """The live children of ``pid``: (pid, state, command line)."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        if int(ppid) == pid:
            out.append((int(entry), state, cmdline))
    return out


def snapshot(pid: int) -> dict[str, Any]:
    """The server's figures, those of its long-lived helper processes (the forkserver, the
    resource tracker: not the per-run workers, which come and go), and its process tree."""
    kids = children(pid)
    helpers = {name: k for k in kids for name in ("forkserver", "resource_tracker") if name in k[2]}
    workers = [w for k in helpers.values() for w in children(k[0])]
    return {
        "server": proc_status(pid),
        "helpers": {name: proc_status(k[0]) for name, k in helpers.items() if k[1] != "Z"},
        "children": len(kids),
        "zombies": sum(1 for k in [*kids, *workers] if k[1] == "Z"),
        "workers": len(workers),
    }


def follow(client: httpx.Client, run_id: int, mode: str, errors: list[str]) -> None:
    """An SSE client on one run: ``end`` reads to the end event, ``mid`` leaves after the
    first event, ``early`` right after the response headers."""
    try:
        with client.stream("GET", f"/runs/{run_id}/events") as r:
            if r.status_code != 200:
                errors.append(f"events of run {run_id}: HTTP {r.status_code}")
                return
            if mode == "early":
                return
            for line in r.iter_lines():
                if mode == "mid" and line.startswith("data: "):
                    return
                if line == "event: end":
                    return
            errors.append(f"events of run {run_id}: closed without an end event")
    except httpx.HTTPError as exc:
        errors.append(f"events of run {run_id}: {type(exc).__name__}: {exc}")


def read_api(url: str, run_ids: list[int], stop: threading.Event, errors: list[str]) -> None:
    """One API client: a run, a page of runs, /health, in turn, until ``stop``."""
    paths = [f"/runs/{run_ids[0]}", "/runs?limit=50", "/health", f"/runs/{run_ids[-1]}"]
    with httpx.Client(base_url=url, timeout=30) as c:
        i = 0
        while not stop.is_set():
            r = c.get(paths[i % len(paths)])
            if r.status_code != 200:
                errors.append(f"GET {paths[i % len(paths)]}: HTTP {r.status_code}")
            i += 1
            time.sleep(0.1)


def burst(client: httpx.Client, barrier: threading.Barrier, errors: list[str]) -> None:
    """One of ``BURST`` clients that ask for a page of 100 runs at the same instant: more
    requests at once than the request thread pool has threads (anyio's 40), so that every
    batch fills the pool to its bound and leaves the same high-water mark.  (The page has
    the same size in every batch: a page growing with the table would need more memory in
    the last batch for its own sake.)"""
    barrier.wait()
    for _ in range(2):
        r = client.get("/runs", params={"limit": 100})
        if r.status_code != 200:
            errors.append(f"GET /runs?limit=100: HTTP {r.status_code}")


def wait_for(check: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not check():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def one_round(
    c: httpx.Client, url: str, problems: list[int], errors: list[str], idle: bool
) -> dict:
    """100 runs with the SSE clients, the API readers and the burst, then (``idle``) the idle
    pause; the batch's summary."""
    r = c.post(
        "/runs",
        json={"problems": problems, "seeds": SEEDS, "time_limit": 10, "config": {}},
    )
    assert r.status_code == 201, r.text
    batch, runs = r.json()["batch"], r.json()["runs"]
    modes = ["end", "mid", "early", "mid"]
    stride = max(1, len(runs) // SSE_CLIENTS)
    targets = [(runs[i * stride], modes[i % len(modes)]) for i in range(SSE_CLIENTS)]
    stop = threading.Event()
    barrier = threading.Barrier(BURST)
    limits = httpx.Limits(max_connections=BURST + SSE_CLIENTS, max_keepalive_connections=BURST)
    with (
        httpx.Client(base_url=url, timeout=60, limits=limits) as shared,
        ThreadPoolExecutor(SSE_CLIENTS + READERS + BURST) as pool,
    ):
        readers = [pool.submit(read_api, url, runs, stop, errors) for _ in range(READERS)]
        readers += [pool.submit(burst, shared, barrier, errors) for _ in range(BURST)]
        followers = []
        for run_id, mode in targets:  # connecting over the batch's run time, not all at once
            followers.append(pool.submit(follow, shared, run_id, mode, errors))
            time.sleep(0.05)
        wait_for(lambda: c.get(f"/batches/{batch}").json()["finished"], 120, f"batch {batch}")
        stop.set()
        for f in [*followers, *readers]:
            f.result()
    wait_for(lambda: c.get("/health").json()["scheduler"]["subscribers"] == 0, 30, "streams")
    if idle:
        time.sleep(IDLE)
        assert c.get("/health").status_code == 200  # retires the threads idle since the load
        time.sleep(0.5)
    summary = c.get(f"/batches/{batch}").json()
    assert summary["total"] == len(runs) == len(problems) * len(SEEDS)
    return summary


def test_descriptors_threads_and_memory_stay_flat_over_300_runs(tmp_path):
    db = tmp_path / "soak.db"
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    errors: list[str] = []
    with (
        server_process(db, port, "--workers", "2") as proc,
        httpx.Client(base_url=url, timeout=60) as c,
    ):
        r = c.post(
            "/problems/generate",
            json={"family": "growing", "split": "test", "count": PROBLEMS, "seed": 0},
        )
        assert r.status_code == 201, r.text
        problems = r.json()["ids"]
        marks = []
        for i in range(-WARMUP, ROUNDS):
            measured = i in (0, ROUNDS - 1)
            summary = one_round(c, url, problems, errors, idle=measured)
            assert summary["counts"].get("solved", 0) == summary["total"], summary["counts"]
            if measured:
                marks.append(snapshot(proc.pid))
        total = c.get("/runs", params={"limit": 1}).json()["total"]
    log = Path(f"{db}.log").read_text(errors="replace")
    first, last = marks
    report = json.dumps({"first_100": first, "last_100": last}, indent=1)
    assert total == (WARMUP + ROUNDS) * len(problems) * len(SEEDS)
    assert not errors, errors[:10]
    assert "Traceback" not in log and "socket.send() raised" not in log, log[-3000:]
    s0, s1 = first["server"], last["server"]
    assert s1["fds"] <= s0["fds"] + FD_ALLOWANCE, report
    assert s1["threads"] <= s0["threads"] + THREAD_ALLOWANCE, report
    assert s1["rss"] <= s0["rss"] * (1 + RSS_TOLERANCE), report
    assert first["helpers"].keys() == last["helpers"].keys(), report
    for name, h0 in first["helpers"].items():
        h1 = last["helpers"][name]
        assert h1["fds"] <= h0["fds"] + 2 and h1["threads"] <= h0["threads"] + 1, report
        assert h1["rss"] <= h0["rss"] * (1 + RSS_TOLERANCE), report
    assert last["children"] <= first["children"] and last["zombies"] == 0, report
    assert last["workers"] <= 2 * 2, report  # spares and busy workers of 2 slots at most
