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
