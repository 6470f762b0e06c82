"""A bound on request bodies, before anything reads them (an ASGI middleware).

A body longer than ``max_body`` bytes is refused with 413, whether the client announced its
length (``content-length``) or streams it in chunks; GET, HEAD and OPTIONS pass untouched.
"""

from __future__ import annotations

import json
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


class BodyLimit:
    """Refuses request bodies over ``max_body`` bytes (413) and passes the rest on, read."""

    def __init__(self, app: ASGIApp, max_body: int) -> None:
        self.app = app
        self.max_body = max_body

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in SAFE_METHODS:
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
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
    """``receive`` that first returns ``first`` (the body already read), then the client's."""
    sent = False

    async def again() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return first
        return await receive()

    return again


async def _send_json(send: Send, status: int, body: dict[str, Any]) -> None:
    data = json.dumps(body).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(data)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": data})
