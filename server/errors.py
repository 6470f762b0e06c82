"""Errors of the REST API: every error a client can cause is a 4xx whose message names the
field (``configs[0].search: Input should be 'bfs' or 'beam'``), never a 500 with a traceback.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import pydantic
from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

log = logging.getLogger("lazytamp.server")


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


async def _on_validation(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = list(exc.errors())
    return JSONResponse(
        status_code=422, content={"detail": describe(errors), "errors": _errors_json(errors)}
    )


async def _on_error(request: Request, exc: Exception) -> JSONResponse:
    """A bug of ours: logged with its traceback here, the client gets only its one line."""
    log.exception("internal error on %s %s", request.method, request.url.path)
    return JSONResponse(
        status_code=500, content={"detail": f"internal error: {type(exc).__name__}: {exc}"}
    )


def install_error_handlers(app: FastAPI) -> None:
    """Request validation errors as 422 naming the field; anything unexpected as a plain 500."""
    app.add_exception_handler(RequestValidationError, _on_validation)
    app.add_exception_handler(Exception, _on_error)
