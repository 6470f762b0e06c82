"""The workbench's REST API (FastAPI; OpenAPI page at /docs) over the SQLite store and the
run scheduler (issue 5; DESIGN.md, "Runs").

Problems are data only: a document names an installed domain (domains/registry.py), whose own
code supplies the streams; nothing executable is ever taken from a request.  Every error a
client can cause is a 4xx with a message naming the field, never a 500.
"""

from __future__ import annotations

import hmac
import json
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import pydantic
from fastapi import FastAPI, Header, HTTPException, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, StreamingResponse
from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.db.schema import RUN_STATUSES, SCHEMA_VERSION
from lazytamp.domains.registry import DOMAINS, ProblemDocument, UnknownDomainError, get_domain
from lazytamp.server.config import ServerConfig
from lazytamp.server.models import GenerateRequest, RunRequest, SolverConfig
from lazytamp.server.scheduler import Scheduler
from lazytamp.server.sse import EventHub, event_stream
from starlette.types import ASGIApp, Message, Receive, Scope, Send

log = logging.getLogger("lazytamp.server")

_SAFE_METHODS = {"GET", "HEAD", "OPTIONS"}


# ---------------------------------------------------------------------- errors


def _loc(loc: tuple[Any, ...] | list[Any], skip_body: bool = True) -> str:
    parts = list(loc)
    if skip_body and parts and parts[0] in ("body", "query", "path", "header"):
        parts = parts[1:] if parts[0] == "body" else parts
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out or "body"


def _describe(errors: list[dict[str, Any]], prefix: str = "") -> str:
    msgs = []
    for err in errors[:10]:
        if err.get("type") == "json_invalid":
            ctx = err.get("ctx", {}) or {}
            msgs.append(f"malformed JSON: {ctx.get('error', err.get('msg'))}")
            continue
        where = _loc(err.get("loc", ()))
        if prefix:
            where = (
                prefix
                if where == "body"
                else f"{prefix}{'' if where.startswith('[') else '.'}{where}"
            )
        msgs.append(f"{where}: {err.get('msg')}")
    if len(errors) > 10:
        msgs.append(f"... and {len(errors) - 10} more")
    return "; ".join(msgs)


def _errors_json(errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [
        {"loc": [str(x) for x in e.get("loc", ())], "msg": str(e.get("msg")), "type": e.get("type")}
        for e in errors[:50]
    ]


class BadInput(HTTPException):
    def __init__(self, message: str, status: int = 422) -> None:
        super().__init__(status_code=status, detail=message)


def _validation(exc: pydantic.ValidationError, prefix: str = "") -> BadInput:
    return BadInput(_describe(exc.errors(), prefix))


# ---------------------------------------------------------------------- ASGI guard


class Guard:
    """Bearer authentication for non-GET requests (when a token is set) and a bound on bodies."""

    def __init__(self, app: ASGIApp, token: str | None, max_body: int) -> None:
        self.app = app
        self.token = token
        self.max_body = max_body

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in _SAFE_METHODS:
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        if self.token is not None:
            auth = headers.get("authorization", "")
            scheme, _, given = auth.partition(" ")
            if scheme.lower() != "bearer" or not hmac.compare_digest(
                given.strip().encode(), self.token.encode()
            ):
                await _send_json(
                    send,
                    401,
                    {"detail": "missing or wrong token: send 'Authorization: Bearer <token>'"},
                    [(b"www-authenticate", b"Bearer")],
                )
                return
        length = headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > self.max_body:
            await _send_json(send, 413, {"detail": self._too_big(int(length))})
            return
        body = bytearray()
        while True:
            message = await receive()
            if message["type"] != "http.request":
                await self.app(scope, _once(message, receive), send)
                return
            body += message.get("body", b"")
            if len(body) > self.max_body:
                await _send_json(send, 413, {"detail": self._too_big(len(body))})
                return
            if not message.get("more_body", False):
                break
        await self.app(
            scope,
            _once({"type": "http.request", "body": bytes(body), "more_body": False}, receive),
            send,
        )

    def _too_big(self, n: int) -> str:
        return f"request body too large: {n} bytes; the limit is {self.max_body} bytes"


def _once(first: Message, receive: Receive) -> Receive:
    sent = False

    async def again() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return first
        return await receive()

    return again


async def _send_json(
    send: Send, status: int, body: dict[str, Any], extra: list[tuple[bytes, bytes]] | None = None
) -> None:
    data = json.dumps(body).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(data)).encode())]
    await send(
        {"type": "http.response.start", "status": status, "headers": headers + (extra or [])}
    )
    await send({"type": "http.response.body", "body": data})


# ---------------------------------------------------------------------- helpers


def _plugin_for_family(family: str, domain: str | None) -> Any:
    if domain is not None:
        try:
            plugin = get_domain(domain)
        except UnknownDomainError as exc:
            raise BadInput(f"domain: {exc}") from None
        except ImportError as exc:
            raise BadInput(f"domain: {domain!r} is registered but not installed ({exc})") from None
        if family not in plugin.families:
            known = ", ".join(plugin.families) or "none"
            raise BadInput(
                f"family: unknown family {family!r} of domain {domain!r}; known: {known}"
            )
        return plugin
    known = []
    for name in DOMAINS:
        try:
            plugin = get_domain(name)
        except ImportError:
            continue
        if family in plugin.families:
            return plugin
        known += [f"{f} ({name})" for f in plugin.families]
    raise BadInput(f"family: unknown family {family!r}; known: {', '.join(known) or 'none'}")


def check_document(doc: ProblemDocument) -> dict[str, Any]:
    """Validate a problem document against its domain; the stored (normalised) JSON."""
    try:
        plugin = get_domain(doc.domain)
    except UnknownDomainError as exc:
        raise BadInput(f"domain: {exc}") from None
    except ImportError as exc:
        raise BadInput(f"domain: {doc.domain!r} is registered but not installed ({exc})") from None
    try:
        checked = plugin.check_document(doc)
    except pydantic.ValidationError as exc:
        raise _validation(exc, "scene") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise BadInput(str(exc)) from None
    return checked.model_dump(mode="json")


def _get_run_or_404(db: Database, run_id: int) -> dict[str, Any]:
    run = queries.get_run(db.read(), run_id)
    if run is None:
        raise HTTPException(404, f"unknown run id {run_id}")
    return run


# ---------------------------------------------------------------------- the app


def create_app(config: ServerConfig | None = None) -> FastAPI:
    """The FastAPI app: opens (and migrates) the database and starts the scheduler on startup."""
    config = config or ServerConfig()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        db = Database(config.db_path)
        hub = EventHub()
        scheduler = Scheduler(db, hub, config)
        scheduler.start()
        app.state.db, app.state.hub, app.state.scheduler = db, hub, scheduler
        try:
            yield
        finally:
            scheduler.stop()
            db.close()

    app = FastAPI(
        title="lazytamp",
        version="0.1.0",
        description="LAZY task and motion planning workbench: problems, runs, search trees, Φ.",
        lifespan=lifespan,
    )
    app.add_middleware(Guard, token=config.token, max_body=config.max_body_bytes)
    app.state.config = config
    page = Query(100, ge=1, le=config.max_page)

    @app.exception_handler(RequestValidationError)
    async def _on_validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = list(exc.errors())
        return JSONResponse(
            status_code=422, content={"detail": _describe(errors), "errors": _errors_json(errors)}
        )

    @app.exception_handler(Exception)
    async def _on_error(request: Request, exc: Exception) -> JSONResponse:  # a bug of ours
        log.exception("internal error on %s %s", request.method, request.url.path)
        return JSONResponse(
            status_code=500, content={"detail": f"internal error: {type(exc).__name__}: {exc}"}
        )

    def db() -> Database:
        return app.state.db

    # ---------------------------------------------------------------- health
    @app.get("/health")
    def health() -> dict[str, Any]:
        return {
            "status": "ok",
            "db": str(config.db_path),
            "schema_version": SCHEMA_VERSION,
            "scheduler": app.state.scheduler.status(),
        }

    # ---------------------------------------------------------------- problems
    @app.post("/problems", status_code=201)
    def post_problem(document: ProblemDocument) -> dict[str, Any]:
        checked = check_document(document)
        with db().write() as conn:
            pid = queries.insert_problem(conn, checked)
        return {"id": pid}

    @app.get("/problems")
    def get_problems(
        family: str | None = None,
        split: str | None = None,
        domain: str | None = None,
        limit: int = page,
        offset: int = Query(0, ge=0),
    ) -> dict[str, Any]:
        rows, total = queries.list_problems(
            db().read(), family=family, split=split, domain=domain, limit=limit, offset=offset
        )
        return {"problems": rows, "total": total}

    @app.post("/problems/generate", status_code=201)
    def generate(req: GenerateRequest) -> dict[str, Any]:
        if req.count > config.max_generate:
            raise BadInput(f"count: at most {config.max_generate} problems per request")
        plugin = _plugin_for_family(req.family, req.domain)
        try:
            docs = plugin.generate(req.family, req.split, req.count, req.seed)
        except pydantic.ValidationError as exc:
            raise _validation(exc) from None
        except (ValueError, RuntimeError) as exc:  # e.g. a family that cannot be drawn so
            raise BadInput(f"cannot generate {req.family!r} problems: {exc}") from None
        stored = [d.model_dump(mode="json") if hasattr(d, "model_dump") else d for d in docs]
        with db().write() as conn:
            ids = [queries.insert_problem(conn, d) for d in stored]
        return {"ids": ids}

    @app.get("/problems/{problem_id}")
    def get_problem(problem_id: int) -> dict[str, Any]:
        problem = queries.get_problem(db().read(), problem_id)
        if problem is None:
            raise HTTPException(404, f"unknown problem id {problem_id}")
        return problem

    @app.delete("/problems/{problem_id}")
    def delete_problem(problem_id: int) -> dict[str, Any]:
        with db().write() as conn:
            if queries.get_problem(conn, problem_id) is None:
                raise HTTPException(404, f"unknown problem id {problem_id}")
            active = queries.active_runs_of_problem(conn, problem_id)
            if active:
                raise HTTPException(
                    409,
                    f"problem {problem_id} has {active} queued or running runs; cancel them first",
                )
            queries.delete_problem(conn, problem_id)
        return {"deleted": problem_id}

    # ---------------------------------------------------------------- runs
    @app.post("/runs", status_code=201)
    def post_runs(req: RunRequest) -> dict[str, Any]:
        if req.problem is not None and req.problems is not None:
            raise BadInput("problems: give either 'problem' or 'problems', not both")
        problems = [req.problem] if req.problem is not None else (req.problems or [])
        if not problems:
            raise BadInput("problems: give 'problem' (an id) or 'problems' (a list of ids)")
        if req.config is not None and req.configs is not None:
            raise BadInput("configs: give either 'config' or 'configs', not both")
        raw_configs = [req.config] if req.config is not None else (req.configs or [{}])
        if req.seed is not None and req.seeds is not None:
            raise BadInput("seeds: give either 'seed' or 'seeds', not both")
        seeds = [req.seed] if req.seed is not None else (req.seeds or [0])
        if req.time_limit > config.max_time_limit:
            raise BadInput(f"time_limit: at most {config.max_time_limit:g} s")
        n = len(problems) * len(raw_configs) * len(seeds)
        if n > config.max_batch_runs:
            raise BadInput(
                f"batch too large: {len(problems)} problems x {len(raw_configs)} configs x"
                f" {len(seeds)} seeds = {n} runs; the limit is {config.max_batch_runs}"
            )
        configs = []
        for i, raw in enumerate(raw_configs):
            try:
                configs.append(SolverConfig.model_validate(raw).model_dump(mode="json"))
            except pydantic.ValidationError as exc:
                where = "config" if req.config is not None else f"configs[{i}]"
                raise _validation(exc, where) from None
        with db().write() as conn:
            missing = sorted(set(problems) - queries.existing_problem_ids(conn, problems))
            if missing:
                raise BadInput(
                    f"problems: unknown problem id(s) {', '.join(map(str, missing[:20]))}"
                )
            specs = [(p, c, s) for p in problems for c in configs for s in seeds]
            batch, ids = queries.create_batch(conn, specs, req.time_limit)
        app.state.scheduler.wake()
        return {"batch": batch, "runs": ids}

    @app.get("/runs")
    def get_runs(
        status: str | None = None,
        batch: int | None = None,
        problem: int | None = None,
        limit: int = page,
        offset: int = Query(0, ge=0),
    ) -> dict[str, Any]:
        if status is not None and status not in RUN_STATUSES:
            raise BadInput(f"status: unknown status {status!r}; one of {', '.join(RUN_STATUSES)}")
        rows, total = queries.list_runs(
            db().read(), status=status, batch=batch, problem=problem, limit=limit, offset=offset
        )
        return {"runs": [queries.finite(r) for r in rows], "total": total}

    @app.get("/runs/{run_id}")
    def get_run(run_id: int) -> dict[str, Any]:
        return queries.finite(_get_run_or_404(db(), run_id))

    @app.post("/runs/{run_id}/cancel")
    def cancel_run(run_id: int) -> dict[str, Any]:
        _get_run_or_404(db(), run_id)
        status = app.state.scheduler.cancel(run_id)
        return {"id": run_id, "status": status}

    @app.get("/runs/{run_id}/tree")
    def get_tree(
        run_id: int,
        format: str = Query("flat", pattern="^(flat|nested)$"),
        depth: int = Query(3, ge=0, le=200),
        limit: int = page,
        offset: int = Query(0, ge=0),
    ) -> dict[str, Any]:
        _get_run_or_404(db(), run_id)
        if format == "nested":
            roots = queries.nested_tree(db().read(), run_id, depth)
            return queries.finite({"run": run_id, "depth": depth, "roots": roots})
        nodes, total = queries.tree_nodes(db().read(), run_id, limit=limit, offset=offset)
        return queries.finite({"run": run_id, "nodes": nodes, "total": total})

    @app.get("/runs/{run_id}/feasibility")
    def get_feasibility(run_id: int) -> dict[str, Any]:
        _get_run_or_404(db(), run_id)
        rows = queries.phi_run_rows(db().read(), run_id)
        return {"run": run_id, "rows": _phi_json(rows), "total": len(rows)}

    @app.get("/scenes/{scene_key}/feasibility")
    def get_scene_feasibility(scene_key: str) -> dict[str, Any]:
        rows = queries.phi_scene_rows(db().read(), scene_key)
        return {"scene": scene_key, "rows": _phi_json(rows), "total": len(rows)}

    @app.get("/runs/{run_id}/events")
    async def get_events(
        request: Request,
        run_id: int,
        since: int = Query(0, ge=0, description="first sequence number to replay"),
        last_event_id: str | None = Header(None),
    ) -> StreamingResponse:
        if queries.run_status(db().read(), run_id) is None:
            raise HTTPException(404, f"unknown run id {run_id}")
        if last_event_id is not None and last_event_id.strip().isdigit():
            since = max(since, int(last_event_id) + 1)
        stream = event_stream(
            db(), app.state.hub, run_id, since, disconnected=request.is_disconnected
        )
        return StreamingResponse(
            stream,
            media_type="text/event-stream",
            headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
        )

    @app.get("/batches/{batch_id}")
    def get_batch(batch_id: int) -> dict[str, Any]:
        summary = queries.batch_summary(db().read(), batch_id)
        if summary is None:
            raise HTTPException(404, f"unknown batch id {batch_id}")
        return queries.finite(summary)

    return app


def _phi_json(rows: list[tuple[str, int, int]]) -> list[dict[str, Any]]:
    return [{"key": k, "attempts": a, "successes": s, "phi": (s + 1) / (a + 1)} for k, a, s in rows]
