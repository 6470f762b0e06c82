"""``lazytamp serve --executor ray``: the server's runs as Ray tasks on a private cluster.

One driver (``drive``, run by ``python -m tests.server.test_ray_worker`` inside a private
network namespace with a two-CPU Ray head and token authentication; tests/ray_namespace.py)
starts the server on that cluster and records what a client sees: the events of a running Ray
task on the SSE stream, a cancel stopping the task and its Ray worker process, a killed Ray
worker's run queued again once (then ``interrupted``), a run solved.  The tests check the
record.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest

from tests.ray_namespace import require_namespace, run_in_cluster

pytestmark = [pytest.mark.slow, pytest.mark.timeout(420)]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"
    except OSError:
        return False


def _task_pid(c: Any, run: int, other: int | None = None, timeout: float = 60) -> int:
    """The pid of the Ray worker process running ``run`` (not ``other``), from /health."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for p in c.get("/health").json()["scheduler"]["processes"]:
            if p["run"] == run and p["pid"] is not None and p["pid"] != other:
                return int(p["pid"])
        time.sleep(0.05)
    raise AssertionError(f"run {run} did not start on a Ray worker")


def _stream_while_running(url: str, c: Any, run: int, want: int) -> dict[str, Any]:
    """Read ``want`` event frames of the run's SSE stream; the run's status after each."""
    import httpx

    seen: list[tuple[int, str, str]] = []
    t0 = time.monotonic()
    with httpx.stream("GET", f"{url}/runs/{run}/events", timeout=60) as r:
        seq = kind = None
        for line in r.iter_lines():
            if line.startswith("id: "):
                seq = int(line[4:])
            elif line.startswith("event: "):
                kind = line[7:]
            elif line.startswith("data: ") and seq is not None:
                seen.append((seq, str(kind), c.get(f"/runs/{run}").json()["status"]))
                if len(seen) >= want:
                    break
            elif line.startswith("data: ") and kind == "end":
                break
    return {"frames": seen, "seconds": time.monotonic() - t0}


def _wait(c: Any, run: int, test: Any, timeout: float = 60) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        row: dict[str, Any] = c.get(f"/runs/{run}").json()
        if test(row):
            return row
        assert time.monotonic() < deadline, row
        time.sleep(0.05)


def drive() -> None:
    """In the namespace: the server on the Ray cluster at $RAY_ADDRESS; findings to $RESULT."""
    import httpx

    from tests.server.conftest import free_port, server_process, wait_runs
    from tests.server.test_runs_live import generate, impossible_problem

    found: dict[str, Any] = {}
    tmp = Path(tempfile.mkdtemp())
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    serve = ["--executor", "ray", "--ray-address", os.environ["RAY_ADDRESS"], "--workers", "2"]
    with (
        server_process(tmp / "ray.db", port, *serve, "--max-requeues", "1") as proc,
        httpx.Client(base_url=url, timeout=30) as c,
    ):
        found["server_pid"] = proc.pid
        slow = impossible_problem(c)  # searches until its deadline: surely running meanwhile
        # events of a running Ray task, live on the SSE stream
        run = c.post("/runs", json={"problem": slow, "time_limit": 30}).json()["runs"][0]
        submitted = time.monotonic()
        pid = _task_pid(c, run)
        found["stream"] = _stream_while_running(url, c, run, want=20)
        found["stream"]["since_submit"] = time.monotonic() - submitted
        found["stream"]["task_pid"] = pid
        # cancel stops the task: the run ends cancelled, its Ray worker process goes
        t0 = time.monotonic()
        c.post(f"/runs/{run}/cancel")
        final = _wait(c, run, lambda r: r["status"] != "running", timeout=30)
        gone = time.monotonic() + 15
        while _alive(pid) and time.monotonic() < gone:
            time.sleep(0.05)
        found["cancel"] = {
            "status": final["status"],
            "message": final["message"],
            "seconds": time.monotonic() - t0,
            "worker_alive": _alive(pid),
        }
        # a killed Ray worker: the run is queued again once, then left interrupted
        run = c.post("/runs", json={"problem": slow, "time_limit": 30}).json()["runs"][0]
        first = _task_pid(c, run)
        time.sleep(0.5)
        os.kill(first, signal.SIGKILL)
        second = _task_pid(c, run, other=first)
        after_first = c.get(f"/runs/{run}").json()
        time.sleep(0.5)
        os.kill(second, signal.SIGKILL)
        final = wait_runs(c, [run], timeout=60)[0]
        found["kill"] = {
            "pids": [first, second],
            "after_first": {k: after_first[k] for k in ("status", "attempts", "interruptions")},
            "final": {k: final[k] for k in ("status", "attempts", "interruptions", "message")},
        }
        # the cluster still does runs: one solved, with its events stored
        ok = generate(c, 1, seed=5)[0]
        nxt = c.post("/runs", json={"problem": ok, "time_limit": 20}).json()["runs"][0]
        done = wait_runs(c, [nxt], timeout=120)[0]
        events = c.get(f"/runs/{nxt}/events", params={"since": 0}, timeout=30).text
        found["solved"] = {"status": done["status"], "events": events.count("\nevent: ")}
        found["server_alive"] = proc.poll() is None
    Path(os.environ["RESULT"]).write_text(json.dumps(found, indent=1))


@pytest.fixture(scope="module")
def record(tmp_path_factory) -> dict[str, Any]:
    require_namespace()
    tmp = tmp_path_factory.mktemp("ray-server")
    return run_in_cluster([sys.executable, "-m", "tests.server.test_ray_worker"], tmp)


def test_events_of_a_running_ray_task_stream_to_an_sse_client(record):
    stream = record["stream"]
    frames = stream["frames"]
    assert len(frames) == 20, stream
    assert [f[0] for f in frames] == list(range(20))  # every event once, in order
    assert all(status == "running" for _, _, status in frames), frames  # live, not replayed
    assert stream["task_pid"] != record["server_pid"]


def test_cancel_stops_a_ray_task(record):
    cancel = record["cancel"]
    assert cancel["status"] == "cancelled", cancel
    assert not cancel["worker_alive"], cancel  # the Ray worker process was killed
    assert cancel["seconds"] < 10, cancel


def test_a_killed_ray_worker_requeues_its_run_once(record):
    kill = record["kill"]
    first, second = kill["pids"]
    assert first != second
    assert kill["after_first"]["interruptions"] == 1, kill
    assert kill["final"]["status"] == "interrupted", kill
    assert kill["final"]["attempts"] == 2 and kill["final"]["interruptions"] == 2, kill
    assert "not queued again" in kill["final"]["message"], kill


def test_the_cluster_still_solves_runs_and_stores_their_events(record):
    assert record["solved"]["status"] == "solved", record["solved"]
    assert record["solved"]["events"] > 0
    assert record["server_alive"]


def test_serve_refuses_a_ray_cluster_it_cannot_reach(tmp_path):
    from tests.server.conftest import lazytamp

    pytest.importorskip("ray")
    base = ["serve", "--headless", "--db", str(tmp_path / "x.db")]
    proc = lazytamp(*base, "--ray-address", "127.0.0.1:1")
    assert proc.returncode == 2 and "give it with --executor ray" in proc.stderr, proc.stderr
    home = tmp_path / "home"  # no Ray token here: refused at once, before serving
    home.mkdir()
    code = (
        "import os, sys; os.environ['HOME'] = sys.argv[1]; from lazytamp.server.cli import main;"
        " sys.exit(main(sys.argv[2:]))"
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            str(home),
            *base,
            "--executor",
            "ray",
            "--ray-address",
            "127.0.0.1:1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "cannot connect to the Ray cluster at 127.0.0.1:1" in proc.stderr, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr


if __name__ == "__main__":
    drive()
