"""``lazytamp view PROBLEM.json [PLAN.json]``: the workbench's 3D view of a problem file, with
no server, database or planner: it prints the view's address (``3D view: http://...``) and
serves it until interrupted (Ctrl-C).  With a plan, the plan is checked as JSON and its actions
counted; playing it back needs the view's playback module.

Exit 0 after an interrupt; 2 for an unreadable or invalid problem or plan (the message names
the file and the field).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

HELP = "open the 3D view of a problem file (and a plan) without a server; prints its URL"
PROBLEM_ID = 1  # the file's problem, as the view asks for it


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("problem", type=Path, help="problem document (JSON)")
    parser.add_argument(
        "plan", type=Path, nargs="?", help="plan document (JSON), e.g. from `lazytamp solve`"
    )
    parser.add_argument(
        "--port", type=int, default=0, help="port on 127.0.0.1 (default 0: a free one)"
    )


@dataclass
class FileSource:
    """One problem document as the view's only problem, with no runs."""

    document: dict[str, Any]

    def problem(self, problem_id: int) -> dict[str, Any] | None:
        return self.document if problem_id == PROBLEM_ID else None

    def run_problem(self, run_id: int) -> int | None:
        return None

    def events(self, run_id: int, since: int, limit: int) -> list[dict[str, Any]]:
        return []


def run(args: argparse.Namespace) -> int:
    from lazytamp.domains.registry import load_document
    from lazytamp.server.commands.validate import read_json, unwrap_solution

    try:
        document = read_json(args.problem)
        if not isinstance(document, dict):
            raise ValueError(f"{args.problem}: a problem document is a JSON object")
        try:
            load_document(document)
        except ValueError as exc:
            raise ValueError(f"{args.problem}: {exc}") from None
        plan = None if args.plan is None else unwrap_solution(read_json(args.plan), args.plan)
    except ValueError as exc:  # pydantic's ValidationError is one
        print(f"lazytamp view: {exc}", file=sys.stderr)
        return 2
    if not 0 <= args.port <= 65535:
        print(f"lazytamp view: --port must be in 0..65535, got {args.port}", file=sys.stderr)
        return 2
    from lazytamp.web.view.server import ViewServer, view_url

    view = ViewServer(FileSource(document), args.port)
    print(f"3D view: {view_url(view.host, view.port, 'problem', PROBLEM_ID)}", flush=True)
    if plan is not None:
        actions = plan.get("actions", []) if isinstance(plan, dict) else []
        print(f"plan: {len(actions)} actions (playback is not part of this view yet)", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        stop.wait()
    except KeyboardInterrupt:
        pass
    finally:
        view.stop()
    return 0
