"""Errors of the REST API: every error a client can cause is a 4xx whose message names the
field (``configs[0].search: Input should be 'bfs' or 'beam'``), never a 500 with a traceback.

A bug of ours is a 500 whose body says only ``internal error`` and a request id (also in the
``X-Request-ID`` header); the exception and its traceback go to the server's log under that
id.  The 500 is answered by ``CatchAll`` inside the app, so the connection stays usable: the
next request a client sends on the same keep-alive connection is served as usual.

Every error the server answers has one body, ``ErrorBody``: ``detail``, a string naming the
problem; ``errors``, one entry per field, on a 422 of the request's validation; ``request_id``
where the server logged the request.  A body that is no JSON (bad syntax, not UTF-8, nested
too deeply for the parser) is a 422 ``malformed JSON: ...`` like any other invalid input.
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Mapping, Sequence
from typing import Any

import pydantic
from fastapi import FastAPI, HTTPException, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from lazytamp.server.bounds import INT64_RANGE, out_of_range

log = logging.getLogger("lazytamp.server")

REQUEST_ID_HEADER = "X-Request-ID"


class FieldError(BaseModel):
    """One field of a refused request: where (``["body", "configs", "0", "search"]``), what."""

    model_config = ConfigDict(extra="forbid")

    loc: list[str] = Field(description="the field's path: its location, then names and indices")
    msg: str = Field(description="what is wrong with it")
    type: str = Field(description="the kind of error (pydantic's error type)")


class ErrorBody(BaseModel):
    """The body of every error the server answers (4xx, and a 500 of a bug of ours)."""

    model_config = ConfigDict(extra="forbid")

    detail: str = Field(description="what is wrong, naming the field: ``field: message; ...``")
    errors: list[FieldError] = Field(
        default_factory=list,
        description="on a 422 of the request's validation: one entry per field (at most 50)",
    )
    request_id: str = Field(
        default="", description="the id under which the server logged the request"
    )


class BadInput(HTTPException):
    """A request the server refuses, with a message naming what is wrong (422 by default)."""

    def __init__(self, message: str, status: int = 422) -> None:
        super().__init__(status_code=status, detail=message)


def _loc(loc: Sequence[Any]) -> str:
    """``("body", "configs", 0, "search")`` as ``configs[0].search`` (body left out)."""
    parts = list(loc)
    if parts and parts[0] == "body":
        parts = parts[1:]
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out or "body"


def describe(errors: Sequence[Mapping[str, Any]], prefix: str = "") -> str:
    """One message for pydantic's errors: ``field: what is wrong`` each, ``; ``-joined."""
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


def _errors_json(errors: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    return [
        {"loc": [str(x) for x in e.get("loc", ())], "msg": str(e.get("msg")), "type": e.get("type")}
        for e in errors[:50]
    ]


def validation_error(exc: pydantic.ValidationError, prefix: str = "") -> BadInput:
    """A pydantic error of a nested document (a domain's scene) as a 422 naming the field."""
    return BadInput(describe(exc.errors(), prefix))


def _validation_response(errors: Sequence[Mapping[str, Any]]) -> JSONResponse:
    return JSONResponse(
        status_code=422, content={"detail": describe(errors), "errors": _errors_json(errors)}
    )


async def _on_validation(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    return _validation_response(list(exc.errors()))


def unparsable_body(cause: BaseException | None) -> str | None:
    """Why a JSON body could not be parsed, for an error other than bad syntax (which FastAPI
    reports itself): ``not UTF-8 ...`` or ``nested too deeply``; None for any other cause."""
    if isinstance(cause, UnicodeDecodeError):
        return f"not UTF-8 (byte 0x{cause.object[cause.start]:02x} at position {cause.start})"
    if isinstance(cause, RecursionError):
        return "nested too deeply"
    if isinstance(cause, ValueError):
        return str(cause)[:200] or type(cause).__name__
    return None


async def _on_http_error(request: Request, exc: Exception) -> Any:
    """An ``HTTPException`` as ``{"detail": ...}``; FastAPI's 400 for a JSON body its parser
    refused otherwise than for its syntax (not UTF-8, too deep) as the 422 of a syntax error."""
    assert isinstance(exc, StarletteHTTPException)
    reason = unparsable_body(exc.__cause__) if exc.status_code == 400 else None
    if reason is not None:
        error = {"type": "json_invalid", "loc": ("body",), "msg": "JSON decode error"}
        return _validation_response([{**error, "ctx": {"error": reason}}])
    return await http_exception_handler(request, exc)


def error_body(exc: BaseException, scope: Scope) -> tuple[int, dict[str, Any], str]:
    """Status, JSON body and request id of the answer to an unexpected exception.  An integer
    of the client's too large for SQLite (server/bounds.py) is the client's error (404 / 422);
    anything else is a bug: logged with its traceback and the id, and the body carries no
    text of the exception."""
    request_id = uuid.uuid4().hex[:16]
    method, path = scope.get("method", ""), scope.get("path", "")
    if isinstance(exc, OverflowError):
        refusal = out_of_range(scope)
        if refusal is None and "SQLite INTEGER" in str(exc):  # from a body no model bounded
            refusal = 422, f"an integer is out of range: integers are 64-bit ({INT64_RANGE})"
        if refusal is not None:
            log.info("request %s: %s %s: integer beyond 64 bits", request_id, method, path)
            return refusal[0], {"detail": refusal[1], "request_id": request_id}, request_id
    log.error("request %s: internal error on %s %s", request_id, method, path, exc_info=exc)
    body = {"detail": f"internal error (request id {request_id})", "request_id": request_id}
    return 500, body, request_id


async def _on_error(request: Request, exc: Exception) -> JSONResponse:
    """Outside ``CatchAll`` (an error of a middleware): the same answer."""
    status, body, request_id = error_body(exc, request.scope)
    return JSONResponse(status_code=status, content=body, headers={REQUEST_ID_HEADER: request_id})


class CatchAll:
    """Answers an exception of a handler with ``error_body`` instead of letting it reach the
    server, which would close the connection after its own 500.  An exception after the
    response started (a stream cut short) is left to the server: the response cannot change."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        except Exception as exc:
            if started:
                raise
            status, body, request_id = error_body(exc, scope)
            response = JSONResponse(
                body, status_code=status, headers={REQUEST_ID_HEADER: request_id}
            )
            await response(scope, receive, send)


def install_error_handlers(app: FastAPI) -> None:
    """Request validation errors as 422 naming the field; anything unexpected through
    ``CatchAll``: an integer beyond 64 bits as the client's error, a bug as a 500 with a
    request id."""
    app.add_exception_handler(RequestValidationError, _on_validation)
    app.add_exception_handler(StarletteHTTPException, _on_http_error)
    app.add_exception_handler(Exception, _on_error)
    app.add_middleware(CatchAll)
