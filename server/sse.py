"""Live events: fan-out of a run's stored events to Server-Sent-Events subscribers.

The path of an event (planner/events.py) from LAZY to a browser: worker callback -> batch over
the worker's pipe -> scheduler thread stores the batch in SQLite (one transaction, sequence
numbers assigned) -> ``EventHub.publish`` -> each subscriber's inbox -> the SSE response.  A
subscriber first replays stored events from a sequence number, then streams live ones; it
registers *before* reading the stored ones and publication happens only *after* the commit,
so it sees every event exactly once (duplicates from the overlap are dropped by seq).

The fan-out never blocks the event loop nor the threads that publish:

- a batch is formatted into SSE frames once, in the publishing thread, for all subscribers;
- a subscriber's inbox is bounded (``max_pending`` events): a subscriber that falls behind
  (a slow client, whose socket does not drain) skips the live batches and, when it next
  reads, catches up from the store instead, at its own pace, without slowing the others;
- a publish wakes each subscriber's stream at most once until it has read (one callback on
  the event loop per subscriber and wake-up, not one per batch);
- a stream writes one chunk per page or batch (not one per event), so the loop gets back
  control between writes and sees a client that left before it writes again.

Listeners (``add_listener``) hear of each publication by run id only: the 3D view uses this to
draw a watched run's events as soon as they are stored, reading them from the store.
"""

from __future__ import annotations

import asyncio
import json
import logging
import threading
from collections import deque
from collections.abc import AsyncIterator, Callable, Sequence
from typing import Any

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.db.schema import TERMINAL_STATUSES

log = logging.getLogger("lazytamp.sse")

Frame = tuple[int, bytes]
"""One stored event as an SSE frame: its sequence number and its bytes."""

REPLAY_PAGE = 2000  # stored events read per query when replaying
MAX_PENDING = 10_000  # live events a subscriber may have waiting before it skips to the store


def format_sse(seq: int | None, kind: str, data: str) -> bytes:
    head = f"id: {seq}\n" if seq is not None else ""
    return f"{head}event: {kind}\ndata: {data}\n\n".encode()


def frames_of(events: Sequence[tuple[int, str, str]]) -> list[Frame]:
    """Stored events (seq, kind, JSON) as SSE frames."""
    return [(seq, format_sse(seq, kind, payload)) for seq, kind, payload in events]


class Subscription:
    """One stream's inbox: filled from any thread, read by the stream on its event loop."""

    def __init__(
        self, hub: EventHub, run_id: int, loop: asyncio.AbstractEventLoop, max_pending: int
    ) -> None:
        self.hub = hub
        self.run_id = run_id
        self.loop = loop
        self.max_pending = max_pending
        self._batches: deque[list[Frame]] = deque()
        self._pending = 0
        self._lock = threading.Lock()
        self._wake = asyncio.Event()
        self._signalled = False
        self.lagged = False  # live batches were skipped: read the store from the last seq
        self.ended = False  # the run reached a final status
        self.skips = 0

    def deliver(self, frames: list[Frame]) -> None:  # from any thread
        with self._lock:
            if not self.lagged:
                if self._pending + len(frames) > self.max_pending:
                    self._batches.clear()
                    self._pending = 0
                    self.lagged = True
                    self.skips += 1
                else:
                    self._batches.append(frames)
                    self._pending += len(frames)
        self._signal()

    def finish(self) -> None:  # from any thread
        with self._lock:
            self.ended = True
        self._signal()

    def _signal(self) -> None:
        with self._lock:
            if self._signalled:
                return
            self._signalled = True
        try:
            self.loop.call_soon_threadsafe(self._wake.set)
        except RuntimeError:  # the loop is closed: nobody reads any more
            pass

    async def wait(self, timeout: float) -> bool:
        """Until something arrived (True) or ``timeout`` passed (False)."""
        try:
            await asyncio.wait_for(self._wake.wait(), timeout=timeout)
        except TimeoutError:
            return False
        return True

    def take(self) -> tuple[list[list[Frame]], bool, bool]:
        """The waiting batches, whether live batches were skipped since the last take (the
        caller then reads the store), and whether the run ended; clears the inbox."""
        with self._lock:
            batches = list(self._batches)
            self._batches.clear()
            self._pending = 0
            lagged, self.lagged = self.lagged, False
            self._wake.clear()
            self._signalled = False
            return batches, lagged, self.ended

    def close(self) -> None:
        self.hub._remove(self)


class EventHub:
    def __init__(self, max_pending: int = MAX_PENDING) -> None:
        self._subs: dict[int, set[Subscription]] = {}
        self._lock = threading.Lock()
        self.max_pending = max_pending
        self._listeners: tuple[Callable[[int], None], ...] = ()

    def add_listener(self, listener: Callable[[int], None]) -> None:
        """Call ``listener(run_id)`` after each publication (new stored events of the run, or
        its end), in the publishing thread: it must only take note, never block (the 3D view
        wakes its timer with it and reads the events from the store)."""
        with self._lock:
            self._listeners = (*self._listeners, listener)

    def remove_listener(self, listener: Callable[[int], None]) -> None:
        with self._lock:
            self._listeners = tuple(x for x in self._listeners if x != listener)

    def _notify(self, run_id: int) -> None:
        for listener in self._listeners:
            try:
                listener(run_id)
            except Exception:  # a listener's fault must not stop the events
                log.exception("event listener failed")

    def subscribe(self, run_id: int, loop: asyncio.AbstractEventLoop) -> Subscription:
        sub = Subscription(self, run_id, loop, self.max_pending)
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

    def _subscribers(self, run_id: int) -> list[Subscription]:
        with self._lock:
            return list(self._subs.get(run_id, ()))

    def has_subscribers(self, run_id: int) -> bool:
        return run_id in self._subs

    def publish(self, run_id: int, events: list[tuple[int, str, str]]) -> None:
        """Stored events (seq, kind, JSON) of a run, after their commit: formatted once here
        (in the publishing thread), handed to every subscriber without waiting for any."""
        if events and self._listeners:
            self._notify(run_id)
        subs = self._subscribers(run_id)
        if not subs or not events:
            return
        frames = frames_of(events)
        for sub in subs:
            sub.deliver(frames)

    def end(self, run_id: int, status: str) -> None:
        """The run reached a final status: subscribers finish their streams."""
        if self._listeners:
            self._notify(run_id)
        for sub in self._subscribers(run_id):
            sub.finish()

    def subscriber_count(self) -> int:
        with self._lock:
            return sum(len(s) for s in self._subs.values())


def _new_frames(batch: list[Frame], last: int) -> list[Frame]:
    """The frames of a batch (ordered by seq) after ``last``."""
    if not batch or batch[-1][0] <= last:
        return []
    if batch[0][0] > last:
        return batch
    return [f for f in batch if f[0] > last]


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
    sub = hub.subscribe(run_id, asyncio.get_running_loop())
    last = since - 1

    def stored_after(after: int) -> tuple[list[Frame], str | None]:
        """A page of stored events after ``after``, formatted, and the run's status (read
        before the page: a final status means the page holds the run's last events)."""
        conn = db.read()  # this worker thread's connection
        status = queries.run_status(conn, run_id)
        return frames_of(queries.events_since(conn, run_id, after + 1, REPLAY_PAGE)), status

    try:
        while True:  # catch up from the store, then live batches until the run ends
            while True:
                page, status = await asyncio.to_thread(stored_after, last)
                if page:
                    last = page[-1][0]
                    yield b"".join(f for _, f in page)
                if len(page) < REPLAY_PAGE:
                    break
            if status is None or status in TERMINAL_STATUSES:
                yield format_sse(None, "end", json.dumps({"run": run_id, "status": status}))
                return
            while True:
                if not await sub.wait(heartbeat):
                    if disconnected is not None and await disconnected():
                        return
                    yield b": keep-alive\n\n"
                    break  # look at the store: the run may have ended unannounced
                batches, lagged, ended = sub.take()
                chunk = b"".join(f for b in batches for _, f in _new_frames(b, last))
                if batches and batches[-1]:
                    last = max(last, batches[-1][-1][0])
                if chunk:
                    yield chunk
                if lagged or ended:
                    break  # skipped batches, or the final events: read them from the store
    finally:
        sub.close()
