"""Measurements of the live 3D view (the view server's ticks: read a run's new events, feed
them to a tab's ``LiveView``, flush it), for benchmarks and for a server started with
``--view-metrics``; nothing is measured otherwise.

For every event a flush drew (its state included the event), the latency from the event's
creation (``t``: wall-clock time in the worker, as the planner's events carry it; the paper's
Algorithm 1 emits them as it runs) to the end of that flush; per flush, how many events it took
and how long the tick lasted; and the CPU time of the threads that do the view's work (the
view server's timer and viser's websocket thread) read from their thread clocks.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

MAX_SAMPLES = 500_000  # latencies kept (the oldest are dropped beyond this)


@dataclass
class ViewMetrics:
    """Counters of the live view's ticks (thread-safe: ticks and readers may race)."""

    max_samples: int = MAX_SAMPLES
    flushes: int = 0  # flushes of a live view (one per tab and tick)
    updates: int = 0  # flushes that drew new events
    events: int = 0  # event rows fed
    tick_seconds: float = 0.0  # wall time of the ticks that fed events (read, feed, flush)
    dropped: int = 0  # latency samples dropped (beyond ``max_samples``)
    latencies: list[float] = field(default_factory=list)  # s, event creation -> flush done
    ticks: list[float] = field(default_factory=list)  # s, duration of each tick that drew
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def record(self, rows: Sequence[dict[str, Any]], started: float, done: float) -> None:
        """One flush of a tab's live view that took ``rows`` (``started``/``done``: wall-clock
        times of the tick's start and of the end of its flush)."""
        with self._lock:
            self.flushes += 1
            if not rows:
                return
            self.updates += 1
            self.events += len(rows)
            self.tick_seconds += done - started
            if len(self.ticks) < self.max_samples:
                self.ticks.append(done - started)
            room = self.max_samples - len(self.latencies)
            times = [done - t for t in (row.get("t") for row in rows) if t is not None]
            if len(times) > room:
                self.dropped += len(times) - max(room, 0)
                times = times[: max(room, 0)]
            self.latencies.extend(times)

    def snapshot(
        self, since: int = 0, threads: Iterable[threading.Thread] = (), ticks_since: int = 0
    ) -> dict[str, Any]:
        """The counters, the latency samples from index ``since`` on (``samples`` says how many
        there are in all), the tick durations from ``ticks_since`` on (``tick_count`` in all),
        and the CPU seconds of ``threads`` by name."""
        with self._lock:
            return {
                "tick_count": len(self.ticks),
                "ticks": self.ticks[max(ticks_since, 0) :],
                "flushes": self.flushes,
                "updates": self.updates,
                "events": self.events,
                "tick_seconds": self.tick_seconds,
                "dropped": self.dropped,
                "samples": len(self.latencies),
                "latencies": self.latencies[max(since, 0) :],
                "thread_cpu": thread_cpu(threads),
                "time": time.time(),
            }


def thread_cpu(threads: Iterable[threading.Thread]) -> dict[str, float]:
    """CPU seconds each live thread has used so far (its thread clock), by thread name."""
    out: dict[str, float] = {}
    for thread in threads:
        ident = thread.ident
        if ident is None or not thread.is_alive():
            continue
        try:
            clock = time.pthread_getcpuclockid(ident)
            out[thread.name] = out.get(thread.name, 0.0) + time.clock_gettime(clock)
        except (OSError, AttributeError):  # the thread ended meanwhile; no thread clocks here
            continue
    return out
