"""The API's OpenAPI document (``/openapi.json``, the ``/docs`` page) says what the server
answers, to the status code and the body.

FastAPI documents each route's success and, for a route with parameters, a 422 whose
``detail`` it says is an array.  The server answers more, and otherwise: every error body is
``ErrorBody`` (server/errors.py), ``detail`` a string.  ``document`` completes each operation
with the statuses the server can give it, each with that body:

- 422, on every operation with a parameter or a body (``detail`` names the field);
- 404, on every operation with an integer path parameter (an unknown id; an integer beyond
  64 bits, server/bounds.py), and where a route declares one itself;
- 413, on every POST / PUT / DELETE: the body limit (server/guard.py) reads any body;
- 401, on the writes that need the token (server/deps.py), when the server has one;
- what a route declares itself with ``refusals`` (a 409, a 503).

It declares the Bearer token where the server reads it: required on those writes; optional
on ``/health``, which tells its holders more; nowhere else.  A query parameter whose bound
is a setting of the server (``limit``: ``max_page``) and the bodies' fields bounded so
(``time_limit``, ``count``) get that bound in the schema, so that what the schema allows the
server accepts.

``allow_head`` answers HEAD on every GET that does not stream (an event stream never ends),
as HTTP defines it: the GET's status and headers, without the body.  The document lists the
GETs only.  A 405 names in ``Allow`` every method of the path (Starlette's names those of
one route only).
"""

from __future__ import annotations

import typing
from collections.abc import Iterator, Sequence
from typing import Any

from fastapi import APIRouter, FastAPI, Request
from fastapi.dependencies.models import Dependant
from fastapi.responses import JSONResponse, StreamingResponse
from fastapi.routing import APIRoute
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from lazytamp.domains.registry import DOMAINS, get_domain
from lazytamp.server.config import ServerConfig
from lazytamp.server.deps import page_limit, require_token, trusted
from lazytamp.server.errors import ErrorBody
from lazytamp.server.guard import SAFE_METHODS
from lazytamp.server.model_store import NAME_PATTERN

ERROR_SCHEMA = "ErrorBody"
ERROR_REF = {"$ref": f"#/components/schemas/{ERROR_SCHEMA}"}
BEARER = "HTTPBearer"

STATUS_TEXT = {
    401: "the server has a token (LAZYTAMP_TOKEN) and the request carries none or another one",
    404: "not found: no such id (nor any integer beyond 64 bits)",
    409: "conflict with the resource's state",
    413: "request body larger than the server's limit",
    422: "invalid input: ``detail`` names each field and what is wrong with it (``errors``: one"
    " entry per field); a body that is no JSON (bad syntax, not UTF-8, nested too deeply) too",
    503: "the server is at a bound of its own; try again later",
}


def refusals(*statuses: int, **texts: str) -> dict[int | str, dict[str, Any]]:
    """``responses=`` of a route that answers ``statuses`` (beyond those ``document`` adds),
    with the error body; ``texts``: a description per status (``s409="..."``)."""
    return {
        s: {"model": ErrorBody, "description": texts.get(f"s{s}", STATUS_TEXT[s])} for s in statuses
    }


def _calls(dependant: Dependant) -> Iterator[Any]:
    for sub in dependant.dependencies:
        yield sub.call
        yield from _calls(sub)


def _error_response(description: str, status: int) -> dict[str, Any]:
    out: dict[str, Any] = {
        "description": description,
        "content": {"application/json": {"schema": ERROR_REF}},
    }
    if status == 401:
        out["headers"] = {"WWW-Authenticate": {"schema": {"type": "string", "const": "Bearer"}}}
    return out


def _statuses(route: APIRoute, method: str, operation: dict[str, Any], token: bool) -> set[int]:
    """The error statuses the server can answer ``method`` of ``route`` with."""
    out = {int(s) for s in operation.get("responses", {}) if s.isdigit() and int(s) >= 400}
    parameters = operation.get("parameters", [])
    if parameters or "requestBody" in operation:
        out.add(422)
    if any(p["in"] == "path" and p.get("schema", {}).get("type") == "integer" for p in parameters):
        out.add(404)
    if method not in SAFE_METHODS:
        out.add(413)
        if token and require_token in set(_calls(route.dependant)):
            out.add(401)
    return out


def _security(route: APIRoute, method: str, token: bool) -> list[dict[str, list[str]]] | None:
    calls = set(_calls(route.dependant))
    if not token:
        return None
    if method not in SAFE_METHODS and require_token in calls:
        return [{BEARER: []}]
    if trusted in calls:
        return [{}, {BEARER: []}]
    return None


def _bound(schema: dict[str, Any], maximum: float) -> None:
    """Sets ``maximum`` on a number schema, or on the number branch of an ``anyOf``."""
    for branch in schema.get("anyOf", [schema]):
        if branch.get("type") in ("integer", "number"):
            branch["maximum"] = maximum


def _closed(schema: dict[str, Any], **keywords: Any) -> None:
    """Sets ``keywords`` (an ``enum``, a ``pattern``) on a string schema, or on the string
    branch of an ``anyOf``."""
    for branch in schema.get("anyOf", [schema]):
        if branch.get("type") == "string":
            branch.update(keywords)


def installed_domains() -> list[str]:
    """The names of the domains whose code imports (``GET /domains`` lists those)."""
    out = []
    for name in sorted(DOMAINS.names()):
        try:
            get_domain(name)
        except ImportError:
            continue
        out.append(name)
    return out


def _close_strings(schema: dict[str, Any]) -> None:
    """The string fields whose values are a closed set (a domain's name) or a pattern (a
    model's name), which the server checks itself, say so in the document."""
    domains: dict[str, Any] = {"enum": installed_domains()}
    model_name: dict[str, Any] = {"pattern": f"^{NAME_PATTERN.pattern}$"}
    components = schema["components"]["schemas"]
    fields = [("ProblemDocument", "domain", domains), ("GenerateRequest", "domain", domains)]
    fields += [("GenerateSource", "domain", domains), ("TrainRequest", "name", model_name)]
    for model, field, keywords in fields:
        prop = components.get(model, {}).get("properties", {}).get(field)
        if prop is not None:
            _closed(prop, **keywords)
    parameters = [("/domains/{name}/place", "post", "name", domains)]
    parameters += [("/domains/{name}/supports", "post", "name", domains)]
    parameters += [("/models", "post", "name", model_name)]
    for path, method, name, keywords in parameters:
        operation = schema["paths"].get(path, {}).get(method, {})
        for p in operation.get("parameters", []):
            if p["name"] == name:
                _closed(p["schema"], **keywords)


def _without_null(schema: dict[str, Any]) -> None:
    """A parameter's schema without the ``null`` of an optional one (``int | None``): a query
    or a header left out is the ``None``; none can carry a JSON null."""
    branches = schema.get("anyOf")
    if branches is None:
        return
    kept = [b for b in branches if b.get("type") != "null"]
    if len(kept) == 1:
        del schema["anyOf"]
        schema.update(kept[0])
    else:
        schema["anyOf"] = kept


def _complete(schema: dict[str, Any], routers: Sequence[APIRouter], config: ServerConfig) -> None:
    token = config.token is not None
    for route in (r for router in routers for r in router.routes):
        if not isinstance(route, APIRoute) or not route.include_in_schema:
            continue
        item = schema["paths"].get(route.path_format, {})
        for method in sorted(route.methods or ()):
            operation = item.get(method.lower())
            if operation is None:
                continue
            responses = operation.setdefault("responses", {})
            for status in sorted(_statuses(route, method, operation, token)):
                text = responses.get(str(status), {}).get("description")
                if status == 422 or text in (None, "", "Unprocessable Content"):
                    text = STATUS_TEXT[status]
                responses[str(status)] = _error_response(text, status)
            security = _security(route, method, token)
            if security is None:
                operation.pop("security", None)
            else:
                operation["security"] = security
            for p in operation.get("parameters", []):
                _without_null(p["schema"])
            if page_limit in set(_calls(route.dependant)):
                for p in operation.get("parameters", []):
                    if p["name"] == "limit" and p["in"] == "query":
                        _bound(p["schema"], config.max_page)
    components = schema.setdefault("components", {}).setdefault("schemas", {})
    for unused in ("HTTPValidationError", "ValidationError"):
        components.pop(unused, None)
    components[ERROR_SCHEMA] = ErrorBody.model_json_schema(
        ref_template="#/components/schemas/{model}"
    )
    for name, sub in components[ERROR_SCHEMA].pop("$defs", {}).items():
        components[name] = sub
    _close_strings(schema)
    bounds = {("RunRequest", "time_limit"): config.max_time_limit}
    bounds[("GenerateRequest", "count")] = config.max_generate
    for (model, field), maximum in bounds.items():
        prop = components.get(model, {}).get("properties", {}).get(field)
        if prop is not None:
            _bound(prop, maximum)


def document(app: FastAPI, config: ServerConfig, routers: Sequence[APIRouter]) -> None:
    """``app.openapi()`` (and ``/openapi.json``) completed as the module says for the routes
    of ``routers`` (included in ``app`` without a prefix), once per generation of FastAPI's
    document."""
    completed: dict[int, dict[str, Any]] = {}

    def openapi() -> dict[str, Any]:
        schema = FastAPI.openapi(app)
        if id(schema) not in completed:
            completed.clear()
            _complete(schema, routers, config)
            completed[id(schema)] = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]  # FastAPI's documented way to extend

    async def method_not_allowed(request: Request, exc: Exception) -> JSONResponse:
        assert isinstance(exc, StarletteHTTPException)
        allowed: set[str] = set()
        for route in (r for router in routers for r in router.routes):
            if isinstance(route, APIRoute) and route.matches(request.scope)[0] != Match.NONE:
                allowed |= route.methods or set()
        headers = dict(exc.headers or {})
        if allowed:
            headers["Allow"] = ", ".join(sorted(allowed))
        return JSONResponse({"detail": exc.detail}, status_code=405, headers=headers)

    app.add_exception_handler(405, method_not_allowed)


def _streams(route: APIRoute) -> bool:
    try:
        returns = typing.get_type_hints(route.endpoint).get("return")
    except (NameError, TypeError):
        return False
    return isinstance(returns, type) and issubclass(returns, StreamingResponse)


def allow_head(router: APIRouter) -> None:
    """A HEAD route, left out of the document, beside every GET route of ``router`` that does
    not stream (before ``router`` is included, once: a router is a module's, shared by every
    app); the server sends no body to a HEAD."""
    routes = [r for r in router.routes if isinstance(r, APIRoute)]
    done = {r.path for r in routes if "HEAD" in (r.methods or ())}
    for route in routes:
        if route.path in done or "GET" not in (route.methods or ()) or _streams(route):
            continue
        router.add_api_route(
            route.path,
            route.endpoint,
            methods=["HEAD"],
            include_in_schema=False,
            response_model=route.response_model,
            response_class=route.response_class,
            status_code=route.status_code,
            dependencies=route.dependencies[len(router.dependencies) :],
            name=f"{route.name}_head",
        )
