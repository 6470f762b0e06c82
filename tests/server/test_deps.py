"""The request dependencies that only read ``app.state`` or compare a header run on the event
loop: a plain ``def`` dependency costs each request a hop through the thread pool, which under
200 concurrent clients doubled the CPU time of ``GET /health``."""

from __future__ import annotations

import inspect

import pytest

from lazytamp.server import deps
from lazytamp.server.config import ServerConfig


@pytest.mark.parametrize(
    "name",
    ["get_db", "get_scheduler", "get_hub", "get_config", "page_limit", "trusted", "require_token"],
)
def test_cheap_dependencies_are_coroutines(name):
    assert inspect.iscoroutinefunction(getattr(deps, name))


def test_holds_token_compares_the_bearer_token():
    from fastapi.security import HTTPAuthorizationCredentials

    def cred(text: str) -> HTTPAuthorizationCredentials:
        return HTTPAuthorizationCredentials(scheme="Bearer", credentials=text)

    open_server = ServerConfig(token=None)
    closed = ServerConfig(token="s3cret")
    assert deps.holds_token(open_server, None)
    assert deps.holds_token(closed, cred(" s3cret "))
    assert not deps.holds_token(closed, cred("other")) and not deps.holds_token(closed, None)


def _concurrent_reads(tmp_path, monkeypatch, gate) -> tuple[int, list[int]]:
    """Eight ``GET /runs`` at once on an app with the runs router, the store's page function
    slowed to 50 ms: (the most that ran at once, the statuses)."""
    import asyncio
    import threading
    import time

    import httpx
    from fastapi import FastAPI

    from lazytamp.db import Database, queries
    from lazytamp.server.routes import runs

    running, most, lock = 0, 0, threading.Lock()
    real = queries.list_runs_json

    def slow(*args, **kwargs):
        nonlocal running, most
        with lock:
            running += 1
            most = max(most, running)
        time.sleep(0.05)
        with lock:
            running -= 1
        return real(*args, **kwargs)

    monkeypatch.setattr(queries, "list_runs_json", slow)
    db = Database(tmp_path / "gate.db")
    config = ServerConfig(db_path=tmp_path / "gate.db", token=None)
    app = FastAPI()
    app.include_router(runs.router)
    app.dependency_overrides[deps.get_db] = lambda: db
    app.dependency_overrides[deps.get_config] = lambda: config
    app.state.read_gate = gate

    async def main() -> list[int]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://t") as client:
            replies = await asyncio.gather(*(client.get("/runs") for _ in range(8)))
        return [r.status_code for r in replies]

    from concurrent.futures import ThreadPoolExecutor

    try:  # a loop of its own, on a thread of its own: the suite may have one running here
        with ThreadPoolExecutor(1) as pool:
            statuses = pool.submit(asyncio.run, main()).result(60)
    finally:
        db.close()
    return most, statuses


def test_reads_of_the_store_pass_the_gate_a_few_at_a_time(tmp_path, monkeypatch):
    gate = deps.read_gate(ServerConfig(read_concurrency=2))
    most, statuses = _concurrent_reads(tmp_path, monkeypatch, gate)
    assert statuses == [200] * 8 and most == 2


def test_without_the_gate_the_thread_pool_runs_them_all_at_once(tmp_path, monkeypatch):
    most, statuses = _concurrent_reads(tmp_path, monkeypatch, None)
    assert statuses == [200] * 8 and most > 2


def test_a_read_concurrency_below_1_is_refused_by_name():
    with pytest.raises(ValueError, match="read_concurrency must be >= 1"):
        ServerConfig(read_concurrency=0)
