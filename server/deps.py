"""What the REST handlers are given (FastAPI ``Depends``): the database, the scheduler, the
live-event hub, the server's settings, the page size of a listing, and the token check.

``create_app`` puts the objects on ``app.state`` when the server starts; a test builds an app
with one router and sets ``app.dependency_overrides[get_db]`` (and the others) instead.
"""

from __future__ import annotations

import asyncio
import hmac
from collections.abc import AsyncIterator
from typing import Annotated, Protocol, cast

from fastapi import Depends, HTTPException, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from lazytamp.db.connection import Database
from lazytamp.server.bounds import INT64_MAX
from lazytamp.server.config import ServerConfig
from lazytamp.server.guard import SAFE_METHODS
from lazytamp.server.sse import EventHub

# The dependencies below are ``async def`` although none awaits: FastAPI runs a plain ``def``
# dependency in its thread pool, one hop (and a wait for the GIL) per dependency per request;
# these only read ``app.state`` or compare a header, so they run on the event loop.


class RunQueue(Protocol):
    """What the handlers ask of the scheduler (server/scheduler.py's ``Scheduler``)."""

    def wake(self) -> None: ...

    def cancel(self, run_id: int) -> str | None: ...

    def status(self) -> dict[str, object]: ...


async def get_db(request: Request) -> Database:
    return cast(Database, request.app.state.db)


async def get_scheduler(request: Request) -> RunQueue:
    return cast(RunQueue, request.app.state.scheduler)


async def get_hub(request: Request) -> EventHub:
    return cast(EventHub, request.app.state.hub)


async def get_config(request: Request) -> ServerConfig:
    return cast(ServerConfig, request.app.state.config)


DB = Annotated[Database, Depends(get_db)]
Queue = Annotated[RunQueue, Depends(get_scheduler)]
Hub = Annotated[EventHub, Depends(get_hub)]
Config = Annotated[ServerConfig, Depends(get_config)]


DEFAULT_PAGE = 100


async def page_limit(
    config: Config,
    limit: Annotated[int | None, Query(ge=1, description=f"default {DEFAULT_PAGE}")] = None,
) -> int:
    """``limit`` of a listing: 1 to ``config.max_page`` (a 422 naming ``limit`` otherwise);
    ``DEFAULT_PAGE`` when not given."""
    if limit is None:
        return DEFAULT_PAGE
    if limit > config.max_page:
        raise RequestValidationError(
            [
                {
                    "type": "less_than_equal",
                    "loc": ("query", "limit"),
                    "msg": f"Input should be less than or equal to {config.max_page}",
                    "input": limit,
                    "ctx": {"le": config.max_page},
                }
            ]
        )
    return limit


Limit = Annotated[int, Depends(page_limit)]
Offset = Annotated[int, Query(ge=0, le=INT64_MAX)]


_bearer = HTTPBearer(auto_error=False, description="LAZYTAMP_TOKEN, when the server has one")


Credentials = Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]


def holds_token(config: ServerConfig, credentials: HTTPAuthorizationCredentials | None) -> bool:
    """Whether the request carries the server's token (compared in constant time), or the
    server has none: the client may then write, and see the server's internals (database
    path, worker pids).  Never an error by itself: reads stay open."""
    if config.token is None:
        return True
    given = credentials.credentials.strip() if credentials is not None else ""
    return hmac.compare_digest(given.encode(), config.token.encode())


async def trusted(config: Config, credentials: Credentials) -> bool:
    """``holds_token`` as a dependency."""
    return holds_token(config, credentials)


Trusted = Annotated[bool, Depends(trusted)]


async def require_token(request: Request, config: Config, credentials: Credentials) -> None:
    """Bearer authentication of every request but GET / HEAD / OPTIONS, when the server has a
    token (``LAZYTAMP_TOKEN``): 401 without it or with another one (compared in constant time)."""
    if request.method in SAFE_METHODS:
        return
    if not holds_token(config, credentials):
        raise HTTPException(
            401,
            "missing or wrong token: send 'Authorization: Bearer <token>'",
            headers={"WWW-Authenticate": "Bearer"},
        )


Authorized = Depends(require_token)


async def store_read(request: Request) -> AsyncIterator[None]:
    """A place among the requests reading the store at once (``ServerConfig.read_concurrency``,
    ``app.state.read_gate``), held while the handler runs in the thread pool; the others wait
    on the event loop.  The ``sqlite3`` module lets go of the GIL around every step of a query,
    so with 40 threads reading at once each row handed the GIL round them: 200 clients on
    ``GET /runs`` cost ~10,000 futex calls and ~45 ms of CPU per request, against 3 ms with two
    readers.  An app built without the gate (a test's) reads ungated."""
    gate = getattr(request.app.state, "read_gate", None)
    if gate is None:
        yield
        return
    async with gate:
        yield


StoreRead = Depends(store_read)


def read_gate(config: ServerConfig) -> asyncio.Semaphore:
    """The gate of ``store_read`` for an app of ``config``."""
    return asyncio.Semaphore(config.read_concurrency)
