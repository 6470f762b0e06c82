"""A small REST client for the command line (``lazytamp submit`` / ``lazytamp runs``)."""

from __future__ import annotations

import os
from typing import Any

import httpx

DEFAULT_SERVER = os.environ.get("LAZYTAMP_SERVER", "http://127.0.0.1:8000")


class ClientError(Exception):
    pass


class Client:
    def __init__(self, server: str = DEFAULT_SERVER, token: str | None = None, timeout: float = 30):
        token = token if token is not None else os.environ.get("LAZYTAMP_TOKEN")
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.server = server.rstrip("/")
        self.http = httpx.Client(base_url=self.server, headers=headers, timeout=timeout)

    def request(self, method: str, path: str, **kwargs: Any) -> Any:
        try:
            r = self.http.request(method, path, **kwargs)
        except httpx.HTTPError as exc:
            raise ClientError(f"cannot reach the server at {self.server}: {exc}") from None
        if r.status_code >= 400:
            try:
                detail = r.json().get("detail", r.text)
            except ValueError:
                detail = r.text
            raise ClientError(f"{method} {path}: HTTP {r.status_code}: {detail}")
        return r.json()

    def get(self, path: str, **params: Any) -> Any:
        return self.request("GET", path, params={k: v for k, v in params.items() if v is not None})

    def post(self, path: str, body: Any) -> Any:
        return self.request("POST", path, json=body)

    def close(self) -> None:
        self.http.close()
