"""The server as an attacker or a careless client meets it: integers beyond SQLite's 64 bits
in every route's parameters and bodies, configurations that cannot run, bad ``Last-Event-ID``
headers, bugs of ours (500s that say nothing of the exception and keep the connection), what
``/health`` tells a stranger, a database the server cannot write, and SSE subscribers on a
busy run that must not starve the API.  All on loopback, each loop bounded."""

from __future__ import annotations

import argparse
import http.client
import json
import logging
import socket
import struct
import threading
import time
from collections.abc import Iterator
from typing import Any
from urllib.parse import urlencode, urlsplit

import httpx
import pytest
from fastapi import FastAPI

from lazytamp.db import Database, queries
from lazytamp.server import deps
from lazytamp.server.config import ServerConfig
from lazytamp.server.errors import install_error_handlers
from lazytamp.server.routes import events, health
from lazytamp.server.sse import EventHub
from tests.db.unprivileged import shared_folder, unprivileged
from tests.server.conftest import live_server, serve_app
from tests.server.routes.conftest import FakeScheduler, add_problem

pytestmark = pytest.mark.timeout(120)

TOKEN = "s3cret"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
TOO_BIG = (2**63, -(2**63) - 1)


@pytest.fixture
def token_server(make_config) -> Iterator[str]:
    with live_server(make_config(workers=1, token=TOKEN)) as url:
        yield url


def _connection(url: str) -> http.client.HTTPConnection:
    parts = urlsplit(url)
    return http.client.HTTPConnection(parts.hostname, parts.port, timeout=10)


def _request(
    conn: http.client.HTTPConnection,
    method: str,
    target: str,
    body: Any = None,
    headers: dict[str, str] | None = None,
) -> tuple[int, dict[str, Any], http.client.HTTPResponse]:
    """One request on a kept-alive connection: status, JSON body (or {}), the response."""
    data = None if body is None else json.dumps(body).encode()
    head = {**AUTH, **(headers or {})}
    if data is not None:
        head["Content-Type"] = "application/json"
    conn.request(method, target, body=data, headers=head)
    response = conn.getresponse()
    raw = response.read()
    try:
        parsed = json.loads(raw) if raw else {}
    except ValueError:
        parsed = {}
    return response.status, parsed if isinstance(parsed, dict) else {}, response


def _still_serves(conn: http.client.HTTPConnection) -> None:
    """The next request on the same connection is answered (not reset)."""
    status, body, _ = _request(conn, "GET", "/health")
    assert status == 200 and body["status"] == "ok"


# ------------------------------------------------------------------ integers beyond 64 bits


def _is_int(schema: dict[str, Any]) -> bool:
    options = schema.get("anyOf", [schema])
    return any(o.get("type") == "integer" for o in options)


def _int_params(spec: dict[str, Any]) -> Iterator[tuple[str, str, dict[str, Any], list]]:
    """(path, method, the integer parameter, every parameter) of each operation."""
    for path, item in spec["paths"].items():
        for method, op in item.items():
            params = op.get("parameters", [])
            for p in params:
                if _is_int(p.get("schema", {})):
                    yield path, method.upper(), p, params


def _target(path: str, params: list, name: str, value: int) -> str:
    """``path`` with ``name`` set to ``value``, other path parameters set to 1 or 'x'."""
    query = {}
    for p in params:
        given = value if p["name"] == name else (1 if _is_int(p["schema"]) else "x")
        if p["in"] == "path":
            path = path.replace("{" + p["name"] + "}", str(given))
        elif p["name"] == name:
            query[p["name"]] = given
    return path + (f"?{urlencode(query)}" if query else "")


def test_every_integer_parameter_is_bounded_to_64_bits(token_server):
    spec = httpx.get(f"{token_server}/openapi.json", timeout=60).json()
    cases = list(_int_params(spec))
    assert len(cases) >= 10  # run ids, problem ids, batch ids, limit, offset, depth, since...
    conn = _connection(token_server)
    for path, method, param, params in cases:
        for value in TOO_BIG:
            target = _target(path, params, param["name"], value)
            headers = {param["name"]: str(value)} if param["in"] == "header" else {}
            status, body, _ = _request(conn, method, target, headers=headers)
            where = f"{method} {target}"
            assert status in (404, 422), f"{where}: {status} {body}"
            if status == 422:
                assert param["name"] in body["detail"], f"{where}: {body}"
            _still_serves(conn)
    conn.close()


def test_a_string_of_digits_is_no_integer_out_of_range(token_server):
    key = "9" * 32  # a scene key (hex) may be all digits: it is a string, and is served
    r = httpx.get(f"{token_server}/scenes/{key}/feasibility", params={"x": "9" * 30})
    assert r.status_code == 200 and r.json()["scene"] == key


def _resolve(spec: dict[str, Any], schema: dict[str, Any]) -> dict[str, Any]:
    ref = schema.get("$ref")
    if ref is None:
        return schema
    return _resolve(spec, spec["components"]["schemas"][ref.rsplit("/", 1)[1]])


def _int_leaves(
    spec: dict[str, Any], schema: dict[str, Any], depth: int = 0
) -> Iterator[tuple[str, Any]]:
    """(where, a body holding only 2^63 there) for each integer field of a body schema, in
    the server's notation of error locations (``configs[0].beam_width``)."""
    schema = _resolve(spec, schema)
    options = [_resolve(spec, o) for o in schema.get("anyOf", [schema])]
    if depth > 3:
        return
    for option in options:
        kind = option.get("type")
        if kind == "integer":
            yield "", 2**63
        elif kind == "array" and "items" in option:
            for where, value in _int_leaves(spec, option["items"], depth + 1):
                yield f"[0]{_dot(where)}", [value]
        elif kind == "object":
            for name, sub in option.get("properties", {}).items():
                for where, value in _int_leaves(spec, sub, depth + 1):
                    yield f"{name}{_dot(where)}", {name: value}


def _dot(where: str) -> str:
    """``where`` joined to what holds it: ``.field`` after a name or an index, ``[0]`` as is."""
    return f".{where}" if where and not where.startswith("[") else where


def test_every_integer_body_field_is_bounded_to_64_bits(token_server):
    spec = httpx.get(f"{token_server}/openapi.json", timeout=60).json()
    conn = _connection(token_server)
    checked = 0
    for path, item in spec["paths"].items():
        for method, op in item.items():
            content = op.get("requestBody", {}).get("content", {})
            if "application/json" not in content or "{" in path:
                continue
            for where, body in _int_leaves(spec, content["application/json"]["schema"]):
                status, answer, _ = _request(conn, method.upper(), path, body)
                assert status == 422, f"{method} {path} {body}: {status} {answer}"
                assert f"{where}: " in answer["detail"], f"{method} {path} {body}: {answer}"
                _still_serves(conn)
                checked += 1
    assert checked >= 8  # problem, problems, seed, seeds, configs' ints, count, ...
    conn.close()


# ------------------------------------------------------------------ bugs of ours and /health


def _buggy_app() -> FastAPI:
    app = FastAPI()
    install_error_handlers(app)

    @app.get("/boom")
    def boom() -> None:
        raise RuntimeError("secret: /srv/private/lazytamp.db pid 4242")

    @app.get("/health")
    def ok() -> dict[str, str]:
        return {"status": "ok"}

    return app


def test_a_500_names_a_request_id_not_the_exception_and_keeps_the_connection(caplog):
    with serve_app(_buggy_app()) as url:
        conn = _connection(url)
        with caplog.at_level(logging.ERROR, logger="lazytamp.server"):
            status, body, response = _request(conn, "GET", "/boom")
        assert status == 500
        request_id = response.getheader("X-Request-ID")
        assert request_id and body["request_id"] == request_id
        assert "secret" not in json.dumps(body) and "RuntimeError" not in json.dumps(body)
        logged = [r for r in caplog.records if request_id in r.getMessage()]
        assert logged and logged[0].exc_info is not None  # the traceback, under that id
        _still_serves(conn)
        conn.close()


def test_health_tells_a_stranger_only_status_and_version(token_server):
    stranger = httpx.get(f"{token_server}/health").json()
    assert stranger == {"status": "ok", "version": stranger["version"]}
    wrong = httpx.get(f"{token_server}/health", headers={"Authorization": "Bearer no"}).json()
    assert set(wrong) == {"status", "version"}
    holder = httpx.get(f"{token_server}/health", headers=AUTH).json()
    assert {"db", "schema_version", "scheduler"} <= set(holder)


# ------------------------------------------------------------------ a database it cannot write


def _serve_args(**kw: Any) -> argparse.Namespace:
    from lazytamp.server.cli import build_parser

    args = build_parser("serve").parse_args(["serve", "--headless", "--log-level", "warning"])
    for name, value in kw.items():
        setattr(args, name, value)
    return args


@pytest.fixture
def not_started(monkeypatch) -> list[Any]:
    """uvicorn.run replaced: records a start instead of serving."""
    started: list[Any] = []
    monkeypatch.setattr("uvicorn.run", lambda *a, **k: started.append(a))
    return started


def test_serve_refuses_a_read_only_database_naming_it(not_started, capsys):
    from lazytamp.server.commands import serve

    with shared_folder() as folder:
        path = folder / "ro.db"
        Database(path).close()
        folder.chmod(0o777)
        path.chmod(0o444)
        with unprivileged():
            code = serve.run(_serve_args(db=path))
    assert code == 2 and not not_started
    err = capsys.readouterr().err
    assert f"database {path}" in err and "read-only" in err


def test_serve_refuses_an_open_non_loopback_bind_unless_insecure(
    tmp_path, not_started, capsys, monkeypatch
):
    from lazytamp.server.commands import serve

    monkeypatch.delenv("LAZYTAMP_TOKEN", raising=False)
    args = _serve_args(db=tmp_path / "x.db", host="0.0.0.0")
    assert serve.run(args) == 2 and not not_started
    assert "LAZYTAMP_TOKEN" in capsys.readouterr().err
    args.insecure = True
    assert serve.run(args) == 0 and len(not_started) == 1


# ------------------------------------------------------------------ SSE on a busy run


def _events_app(db: Database, hub: EventHub, config: ServerConfig) -> FastAPI:
    app = FastAPI()
    install_error_handlers(app)
    app.include_router(events.router)
    app.include_router(health.router)
    scheduler = FakeScheduler()
    app.dependency_overrides[deps.get_db] = lambda: db
    app.dependency_overrides[deps.get_hub] = lambda: hub
    app.dependency_overrides[deps.get_config] = lambda: config
    app.dependency_overrides[deps.get_scheduler] = lambda: scheduler
    return app


def _stalled(url: str, run: int) -> socket.socket:
    """A subscriber that never reads (a slow client)."""
    parts = urlsplit(url)
    sock = socket.create_connection((parts.hostname, parts.port), timeout=10)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.sendall(f"GET /runs/{run}/events HTTP/1.1\r\nHost: x\r\n\r\n".encode())
    return sock


def _read_stream(url: str, run: int, out: list[bytes], timeout: float) -> None:
    """A subscriber that reads everything until the stream ends."""
    data = bytearray()
    with httpx.stream("GET", f"{url}/runs/{run}/events", timeout=timeout) as r:
        for chunk in r.iter_bytes():
            data += chunk
    out.append(bytes(data))


def _ids(data: bytes) -> list[int]:
    return [int(line[4:]) for line in data.split(b"\n") if line.startswith(b"id: ")]


def test_sse_subscribers_on_a_busy_run_do_not_starve_the_api(tmp_path, caplog):
    db = Database(tmp_path / "busy.db")
    hub = EventHub()
    config = ServerConfig(db_path=db.path, workers=1, token=None)
    pid = add_problem(db)
    with db.write() as conn:
        _, (busy,) = queries.create_batch(conn, [(pid, "{}", 0)], 60.0)
        queries.claim_next_run(conn)
    stop = threading.Event()
    published = [0]

    def publish() -> None:  # the scheduler thread of a run that floods events (~10,000/s)
        seq = 0
        while not stop.is_set():
            batch = [
                {"kind": "stream_evaluated", "t": seq + i, "pad": "x" * 100} for i in range(500)
            ]
            with db.write() as conn:
                stored = queries.insert_events(conn, busy, seq, batch)
            hub.publish(busy, stored)
            seq += len(batch)
            published[0] = seq
            time.sleep(0.05)
        with db.write() as conn:
            queries.finish_run(conn, busy, status="solved", message="solved")
        hub.end(busy, "solved")

    latencies: list[float] = []
    received: list[bytes] = []
    with caplog.at_level(logging.WARNING), serve_app(_events_app(db, hub, config)) as url:
        stalled = [_stalled(url, busy) for _ in range(4)]
        readers = [
            threading.Thread(target=_read_stream, args=(url, busy, received, 60)) for _ in range(8)
        ]
        for t in readers:
            t.start()
        publisher = threading.Thread(target=publish)
        publisher.start()
        with httpx.Client(base_url=url, timeout=30) as client:
            t_end = time.monotonic() + 4.0
            while time.monotonic() < t_end:
                t0 = time.perf_counter()
                assert client.get("/health").status_code == 200
                latencies.append(time.perf_counter() - t0)
                time.sleep(0.05)
        for s in stalled:  # the slow clients leave abruptly (RST) while the run goes on
            s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            s.close()
        time.sleep(0.5)
        stop.set()
        publisher.join(30)
        for t in readers:
            t.join(60)
    db.close()
    assert published[0] >= 5000 and len(latencies) >= 10
    # about 0.2 s on 2 busy cores; the fan-out of one frame per event took 2 s and more
    assert max(latencies) < 1.5, f"/health took up to {max(latencies):.2f} s"
    assert len(received) == len(readers)
    for data in received:  # every reader got every event once, in order, then the end
        assert _ids(data) == list(range(published[0])), "events lost or repeated"
        assert data.rstrip().endswith(b'"status": "solved"}')
    floods = [r for r in caplog.records if "socket.send() raised exception" in r.getMessage()]
    assert len(floods) < 20, f"{len(floods)} lines of 'socket.send() raised exception'"
