"""Live events: fan-out of a run's stored events to Server-Sent-Events subscribers.

The path of an event (planner/events.py) from LAZY to a browser: worker callback -> batch over
the worker's pipe -> scheduler thread stores the batch in SQLite (one transaction, sequence
numbers assigned) -> ``EventHub.publish`` -> each subscriber's asyncio queue -> the SSE
response.  A subscriber first replays stored events from a sequence number, then streams live
ones; it registers *before* reading the stored ones and publication happens only *after* the
commit, so it sees every event exactly once (duplicates from the overlap are dropped by seq).
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import AsyncIterator, Callable
from typing import Any

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.db.schema import TERMINAL_STATUSES

END = object()


class Subscription:
    def __init__(self, hub: EventHub, run_id: int, loop: asyncio.AbstractEventLoop) -> None:
        self.hub = hub
        self.run_id = run_id
        self.loop = loop
        self.queue: asyncio.Queue[Any] = asyncio.Queue()

    def deliver(self, item: Any) -> None:  # from any thread
        self.loop.call_soon_threadsafe(self.queue.put_nowait, item)

    def close(self) -> None:
        self.hub._remove(self)


class EventHub:
    def __init__(self) -> None:
        self._subs: dict[int, set[Subscription]] = {}
        self._lock = threading.Lock()

    def subscribe(self, run_id: int, loop: asyncio.AbstractEventLoop) -> Subscription:
        sub = Subscription(self, run_id, loop)
        with self._lock:
            self._subs.setdefault(run_id, set()).add(sub)
        return sub

    def _remove(self, sub: Subscription) -> None:
        with self._lock:
            subs = self._subs.get(sub.run_id)
            if subs is not None:
                subs.discard(sub)
                if not subs:
                    del self._subs[sub.run_id]

    def has_subscribers(self, run_id: int) -> bool:
        return run_id in self._subs

    def publish(self, run_id: int, events: list[tuple[int, str, str]]) -> None:
        """Stored events (seq, kind, JSON) of a run, after their commit."""
        with self._lock:
            subs = list(self._subs.get(run_id, ()))
        for sub in subs:
            sub.deliver(events)

    def end(self, run_id: int, status: str) -> None:
        """The run reached a final status: subscribers finish their streams."""
        with self._lock:
            subs = list(self._subs.get(run_id, ()))
        for sub in subs:
            sub.deliver((END, status))

    def subscriber_count(self) -> int:
        with self._lock:
            return sum(len(s) for s in self._subs.values())


def format_sse(seq: int | None, kind: str, data: str) -> bytes:
    head = f"id: {seq}\n" if seq is not None else ""
    return f"{head}event: {kind}\ndata: {data}\n\n".encode()


async def event_stream(
    db: Database,
    hub: EventHub,
    run_id: int,
    since: int,
    *,
    heartbeat: float = 10.0,
    disconnected: Callable[[], Any] | None = None,
) -> AsyncIterator[bytes]:
    """SSE frames for one run: stored events from ``since``, then live ones, then ``end``."""
    loop = asyncio.get_running_loop()
    sub = hub.subscribe(run_id, loop)
    try:
        last = since - 1

        async def replay() -> list[tuple[int, str, str]]:
            return await asyncio.to_thread(queries.events_since, db.read(), run_id, last + 1, 2000)

        while True:  # replay stored events in pages
            page = await replay()
            for seq, kind, payload in page:
                yield format_sse(seq, kind, payload)
                last = seq
            if len(page) < 2000:
                break
        check_status = True
        while True:
            if check_status:
                status = await asyncio.to_thread(queries.run_status, db.read(), run_id)
                if status is None or status in TERMINAL_STATUSES:
                    for seq, kind, payload in await replay():  # committed before the final status
                        if seq > last:
                            yield format_sse(seq, kind, payload)
                            last = seq
                    yield format_sse(None, "end", json.dumps({"run": run_id, "status": status}))
                    return
                check_status = False
            try:
                item = await asyncio.wait_for(sub.queue.get(), timeout=heartbeat)
            except TimeoutError:
                if disconnected is not None and await disconnected():
                    return
                check_status = True
                yield b": keep-alive\n\n"
                continue
            if isinstance(item, tuple) and item and item[0] is END:
                check_status = True
                continue
            for seq, kind, payload in item:
                if seq > last:
                    yield format_sse(seq, kind, payload)
                    last = seq
    finally:
        sub.close()
