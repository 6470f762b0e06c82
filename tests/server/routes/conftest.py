"""Unit tests of one router at a time: a small FastAPI app with just that router, the error
handlers, and its dependencies overridden -- a temp-file Database, a fake scheduler, a
ServerConfig -- called in-process with Starlette's TestClient (no server, no workers)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from types import ModuleType
from typing import Any

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from lazytamp.db import Database, queries
from lazytamp.server import deps
from lazytamp.server.config import ServerConfig
from lazytamp.server.errors import install_error_handlers
from lazytamp.server.sse import EventHub


class FakeScheduler:
    """Records what the handlers ask of the scheduler."""

    def __init__(self) -> None:
        self.woken = 0
        self.cancelled: list[int] = []

    def wake(self) -> None:
        self.woken += 1

    def cancel(self, run_id: int) -> str | None:
        self.cancelled.append(run_id)
        return "cancelled"

    def status(self) -> dict[str, object]:
        return {"workers": 0, "busy": 0}


@pytest.fixture
def db(tmp_path) -> Iterator[Database]:
    d = Database(tmp_path / "routes.db")
    yield d
    d.close()


@pytest.fixture
def scheduler() -> FakeScheduler:
    return FakeScheduler()


@pytest.fixture
def make_client(db, scheduler, tmp_path) -> Iterator[Callable[..., TestClient]]:
    """``make_client(router_module, **ServerConfig fields)``: a client of an app with that router."""
    clients: list[TestClient] = []

    def make(module: ModuleType, **settings: Any) -> TestClient:
        settings.setdefault("db_path", tmp_path / "routes.db")
        settings.setdefault("workers", 1)
        settings.setdefault("token", None)
        config = ServerConfig(**settings)
        hub = EventHub()
        app = FastAPI()
        install_error_handlers(app)
        app.include_router(module.router)
        app.dependency_overrides[deps.get_db] = lambda: db
        app.dependency_overrides[deps.get_scheduler] = lambda: scheduler
        app.dependency_overrides[deps.get_config] = lambda: config
        app.dependency_overrides[deps.get_hub] = lambda: hub
        client = TestClient(app, raise_server_exceptions=False)
        clients.append(client)
        return client

    yield make
    for c in clients:
        c.close()


def problem_doc(name: str = "p", split: str = "train") -> dict[str, Any]:
    """A problem document as the store keeps it (the store itself does not check domains)."""
    return {
        "domain": "pickplace2d",
        "name": name,
        "family": "growing",
        "split": split,
        "seed": 1,
        "scene": {"n": 1},
        "init": [],
        "goal": [],
    }


def add_problem(db: Database, **kw: Any) -> int:
    with db.write() as conn:
        return queries.insert_problem(conn, problem_doc(**kw))


def add_runs(db: Database, problem: int, n: int = 1, config: str = "{}") -> tuple[int, list[int]]:
    with db.write() as conn:
        return queries.create_batch(conn, [(problem, config, s) for s in range(n)], 5.0)
