"""``lazytamp serve``: the REST API, the run scheduler and its worker processes in one command.

The workbench page is served at ``/``; its log line says where (``workbench: http://...``).
``--headless`` serves the same page without the 3D view; otherwise the 3D view (viser) listens
on 127.0.0.1 on a free port, or ``--viser-port``, and its log line says where
(``3D view: http://127.0.0.1:PORT/``).

A database the server cannot write, or a file that is no store of this version (not SQLite,
another program's, a newer schema), is refused before it starts (exit 2, naming the file), and
so is a non-loopback ``--host`` without ``LAZYTAMP_TOKEN`` unless ``--insecure`` is given.
``--executor ray --ray-address HOST:PORT`` does the runs as tasks on a Ray cluster
(``lazytamp.server.ray_worker``; ``--workers`` at a time, by default the cluster's CPUs); a
cluster that cannot be reached is refused before the server starts (exit 2).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

LOOPBACK = ("127.0.0.1", "localhost", "::1")

HELP = "run the workbench server (the page at /, the REST API with /docs, run queue, workers)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    parser.add_argument(
        "--db", type=Path, default=Path("lazytamp.db"), help="SQLite file (default ./lazytamp.db)"
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes running LAZY at once (default: CPU count; with --executor ray"
        " the Ray cluster's CPUs)",
    )
    parser.add_argument(
        "--headless", action="store_true", help="the workbench page without the 3D view (no viser)"
    )
    parser.add_argument(
        "--viser-port",
        type=int,
        default=0,
        help="port of the 3D view on 127.0.0.1 (default 0: a free one; the log says which)",
    )
    parser.add_argument(
        "--view-metrics",
        action="store_true",
        help="the 3D view measures its latency and CPU time (GET /view/metrics; for benchmarks)",
    )
    parser.add_argument(
        "--runs-per-process",
        type=int,
        default=1,
        help="runs a worker process does before it is replaced (default 1: a fresh process per run)",
    )
    parser.add_argument(
        "--worker-niceness",
        type=int,
        default=10,
        metavar="N",
        help="worker processes plan at this much lower CPU priority than the server, 0 to 19"
        " (default 10: the API and event streams answer while every core plans; 0: the same)",
    )
    parser.add_argument(
        "--start-method",
        choices=["spawn", "forkserver"],
        default="forkserver",
        help="how worker processes start (default forkserver: forked from a clean process that"
        " imported the planner once, much faster to start; spawn: a fresh interpreter each)",
    )
    parser.add_argument(
        "--executor",
        choices=["local", "ray"],
        default="local",
        help="where runs are done: local worker processes (default) or ray (one Ray task per"
        " run on the cluster at --ray-address; --workers runs at a time)",
    )
    parser.add_argument(
        "--ray-address",
        default=None,
        metavar="HOST:PORT",
        help="--executor ray: the Ray cluster's head (default: the cluster this machine joined)",
    )
    parser.add_argument(
        "--max-requeues",
        type=int,
        default=1,
        help="times a run interrupted by a server stop is queued again (default 1)",
    )
    parser.add_argument(
        "--insecure",
        action="store_true",
        help="allow binding a non-loopback address without LAZYTAMP_TOKEN (anyone who can"
        " reach it may then submit runs and delete problems)",
    )
    parser.add_argument(
        "--log-level", default="info", choices=["debug", "info", "warning", "error"]
    )


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from lazytamp.db.connection import StoreRefused, check_database, check_writable
    from lazytamp.server.app import create_app
    from lazytamp.server.config import ServerConfig
    from lazytamp.server.lock import DatabaseInUse, check_free

    logging.basicConfig(
        level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    log = logging.getLogger("lazytamp.serve")
    executor = getattr(args, "executor", "local")
    workers = getattr(args, "workers", None)
    ray_address = getattr(args, "ray_address", None)
    if ray_address is not None and executor != "ray":
        print(
            "lazytamp serve: --ray-address names a Ray cluster: give it with --executor ray",
            file=sys.stderr,
        )
        return 2
    if executor == "ray":
        from lazytamp.server.ray_cluster import RayUnavailable, cluster_cpus, connect

        try:
            ray = connect(ray_address)  # once, before serving: a bad address is refused here
        except RayUnavailable as exc:
            print(f"lazytamp serve: --executor ray: {exc}", file=sys.stderr)
            return 2
        workers = cluster_cpus(ray) if workers is None else workers
    try:
        config = ServerConfig(
            db_path=args.db,
            host=args.host,
            port=args.port,
            workers=(os.cpu_count() or 1) if workers is None else workers,
            headless=args.headless,
            viser_port=getattr(args, "viser_port", 0),
            view_metrics=getattr(args, "view_metrics", False),
            runs_per_process=args.runs_per_process,
            worker_niceness=getattr(args, "worker_niceness", 10),
            max_requeues=args.max_requeues,
            start_method=args.start_method,
            executor=executor,
            ray_address=ray_address,
        )
    except ValueError as exc:
        print(f"lazytamp serve: {exc}", file=sys.stderr)
        return 2
    if args.db.parent and not args.db.parent.exists():
        print(f"lazytamp serve: --db: folder {args.db.parent} does not exist", file=sys.stderr)
        return 2
    try:
        check_database(config.db_path)  # reads only: a refused file is left as it was
        check_writable(config.db_path)  # before the lock file is made beside it
        check_free(config.db_path)
    except (StoreRefused, DatabaseInUse) as exc:
        print(f"lazytamp serve: {exc}", file=sys.stderr)
        return 2
    if config.host not in LOOPBACK and not config.token:
        if not getattr(args, "insecure", False):
            print(
                f"lazytamp serve: --host {config.host} is reachable from other machines: set"
                " LAZYTAMP_TOKEN (clients then send it), or pass --insecure to serve it open",
                file=sys.stderr,
            )
            return 2
        log.warning(
            "binding %s without LAZYTAMP_TOKEN (--insecure): anyone who can reach it may"
            " submit runs",
            config.host,
        )
    log.info(
        "database %s, %d worker(s)%s, API http://%s:%d/docs",
        config.db_path.resolve(),
        config.workers,
        " (Ray tasks)" if config.executor == "ray" else "",
        config.host,
        config.port,
    )
    host = f"[{config.host}]" if ":" in config.host else config.host
    log.info(
        "workbench: http://%s:%d/%s", host, config.port, " (headless)" if config.headless else ""
    )
    try:
        uvicorn.run(
            create_app(config),
            host=config.host,
            port=config.port,
            log_level=args.log_level,
            timeout_graceful_shutdown=3,  # open event streams must not hold up a Ctrl-C
        )
    except OSError as exc:
        print(f"lazytamp serve: {exc}", file=sys.stderr)
        return 1
    return 0
