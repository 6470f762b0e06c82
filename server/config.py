"""Settings of ``lazytamp serve``: database file, workers, limits, security.

Defaults are safe for a laptop: bind 127.0.0.1, one worker process per CPU, bounded request
bodies and batches.  ``LAZYTAMP_TOKEN`` (environment) turns on Bearer authentication for every
non-GET request.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from lazytamp.db.event_budget import EventLimit


def _default_token() -> str | None:
    return os.environ.get("LAZYTAMP_TOKEN") or None


@dataclass
class ServerConfig:
    db_path: Path = Path("lazytamp.db")
    host: str = "127.0.0.1"
    port: int = 8000
    workers: int = field(default_factory=lambda: os.cpu_count() or 1)
    token: str | None = field(default_factory=_default_token)
    headless: bool = False  # no 3D view: viser is neither started nor imported
    viser_port: int = 0  # the 3D view's port (0: a free one)
    view_metrics: bool = False  # the 3D view measures itself (GET /view/metrics; benchmarks)
    # bounds on what a client may send
    max_body_bytes: int = 4 * 1024 * 1024
    max_batch_runs: int = 2000
    max_generate: int = 1000
    max_page: int = 1000
    max_time_limit: float = 3600.0
    max_event_streams: int = 1000  # SSE streams open at once (one more is a 503)
    # scheduling
    max_requeues: int = 1  # times a run interrupted by a server stop is queued again
    runs_per_process: int = 1  # a worker process exits after this many runs (1: fresh per run)
    # worker processes plan at this much lower CPU priority (os.nice) than the server, so the
    # API and the event streams answer while every core plans; a worker loses time to them only
    # while they have work (0: the server's priority)
    worker_niceness: int = 10
    # request handlers reading the store at once (server/deps.py's store_read); more wait on the
    # event loop: sqlite3 hands the GIL round every reading thread at each row
    read_concurrency: int = 2
    # "forkserver" (default): forked from a clean process that imported the planner and the
    # domains once (pybullet is connected only inside runs; ~25x more runs/min on small
    # problems); "spawn": every worker a fresh interpreter (about 1.3 s of imports each)
    start_method: str = "forkserver"
    # where runs are done: "local" worker processes, or "ray": one Ray task per run on the
    # cluster at ray_address (None: the cluster this machine joined with `ray start`)
    executor: str = "local"
    ray_address: str | None = None
    cancel_grace: float = 0.5  # s after a cancel before the worker process is killed
    deadline_grace: float = 5.0  # s past a run's time limit before its worker is killed
    event_flush_interval: float = 0.02  # s: longest an event waits in the worker's batch
    event_batch_size: int = 500
    event_rate: float = 10_000.0  # events/s per run stored and relayed after the burst ...
    event_burst: float = 20_000.0  # ... of this many; the excess is counted (events_dropped)
    poll_interval: float = 0.25  # s between queue polls when nothing wakes the scheduler
    # a run's stored events (db/event_budget.py): past half, thinned out and summarized; 0: all
    event_budget: int = 100_000  # events stored per run at most ...
    event_budget_bytes: int = 45_000_000  # ... and bytes of file they take
    event_summary_interval: float = 1.0  # s of a run between summaries past half the budget

    def __post_init__(self) -> None:
        self.db_path = Path(self.db_path)
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        if self.start_method not in ("spawn", "forkserver"):
            raise ValueError(f"start_method must be spawn or forkserver, got {self.start_method!r}")
        if self.executor not in ("local", "ray"):
            raise ValueError(f"executor must be local or ray, got {self.executor!r}")
        if not 0 <= self.viser_port <= 65535:
            raise ValueError(f"viser_port must be in 0..65535, got {self.viser_port}")
        if self.runs_per_process < 1:
            raise ValueError(f"runs_per_process must be >= 1, got {self.runs_per_process}")
        if self.read_concurrency < 1:
            raise ValueError(f"read_concurrency must be >= 1, got {self.read_concurrency}")
        if not 0 <= self.worker_niceness <= 19:
            raise ValueError(f"worker_niceness must be in 0..19, got {self.worker_niceness}")
        self.event_limit()  # a ValueError naming the bad value

    def event_limit(self) -> EventLimit:
        """A run's event budget (``event_budget`` 0: none)."""
        return EventLimit(self.event_budget, self.event_budget_bytes, self.event_summary_interval)
