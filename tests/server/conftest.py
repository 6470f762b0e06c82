"""Live servers for the REST tests: a real uvicorn on a free 127.0.0.1 port, stopped afterwards."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn

from lazytamp.server.app import create_app
from lazytamp.server.config import ServerConfig

REPO = Path(__file__).resolve().parents[2]


def lazytamp(*args: str, cwd: Path = REPO, timeout: float = 120) -> subprocess.CompletedProcess:
    """``lazytamp ARGS...`` as a subprocess (without LAZYTAMP_TOKEN), its output captured."""
    env = {k: v for k, v in os.environ.items() if k != "LAZYTAMP_TOKEN"}
    return subprocess.run(
        [sys.executable, "-m", "lazytamp.server.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def free_socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    return sock


def free_port() -> int:
    with contextlib.closing(free_socket()) as s:
        return s.getsockname()[1]


@contextlib.contextmanager
def live_server(config: ServerConfig) -> Iterator[str]:
    """The app of ``config`` served by uvicorn in a thread (``serve_app``); yields the base URL."""
    with serve_app(create_app(config)) as url:
        yield url


@contextlib.contextmanager
def serve_app(app: Any) -> Iterator[str]:
    """uvicorn serving ``app`` in a thread, once it has bound its socket and run its startup
    (``server.started``; a request sent before that finds no app state); yields the base URL."""
    sock = free_socket()
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("the test server did not start")
        time.sleep(0.02)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(30)
        sock.close()


@contextlib.contextmanager
def server_process(
    db: Path, port: int, *extra: str, token: str | None = None
) -> Iterator[subprocess.Popen]:
    """``lazytamp serve`` as its own process (for kill -9); yields the process once it answers.
    It requires ``token`` for writes when one is given (``LAZYTAMP_TOKEN``), else none.

    Its output goes to ``<db>.log`` (a pipe nobody reads could fill up and block the server)."""
    env = dict(os.environ)
    env.pop("LAZYTAMP_TOKEN", None)
    if token is not None:
        env["LAZYTAMP_TOKEN"] = token
    log = open(f"{db}.log", "ab")  # noqa: SIM115 - closed below
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lazytamp.server.cli",
            "serve",
            "--headless",
            "--db",
            str(db),
            "--port",
            str(port),
            "--log-level",
            "warning",
            *extra,
        ],
        cwd=REPO,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        preexec_fn=die_with_parent,
    )
    try:
        wait_healthy(f"http://127.0.0.1:{port}", proc)
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
        log.close()


def die_with_parent() -> None:
    """preexec_fn: the server subprocess dies if the test process does (no stray servers)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def wait_healthy(url: str, proc: subprocess.Popen | None = None, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"server exited with {proc.returncode} before it answered")
        try:
            if httpx.get(url + "/health", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    raise RuntimeError(f"server at {url} did not become healthy")


def wait_runs(client: httpx.Client, ids: list[int], timeout: float = 60) -> list[dict]:
    """Poll until every run in ``ids`` has a final status; returns them."""
    terminal = {"solved", "failed", "cancelled", "interrupted"}
    deadline = time.monotonic() + timeout
    while True:
        runs = [client.get(f"/runs/{i}").json() for i in ids]
        if all(r["status"] in terminal for r in runs):
            return runs
        if time.monotonic() > deadline:
            raise AssertionError(f"runs not finished: {[(r['id'], r['status']) for r in runs]}")
        time.sleep(0.1)


@pytest.fixture
def make_config(tmp_path):
    def make(**kw) -> ServerConfig:
        kw.setdefault("db_path", tmp_path / "lazytamp.db")
        kw.setdefault("workers", 2)
        kw.setdefault("token", None)
        kw.setdefault("headless", True)  # no 3D view unless a test asks for one
        return ServerConfig(**kw)

    return make
