"""``lazytamp view PROBLEM.json [PLAN.json]``: the workbench's 3D view of a problem file, with
no server, database or planner: it prints the view's address (``3D view: http://...``) and
serves it until interrupted (Ctrl-C).  With a plan (a plan document, or the output of
``lazytamp solve --json``), the view's panel plays it back: play / pause, a time slider, steps
to the next / previous action; a domain without playback hooks shows the problem alone, with a
note.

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

    def run_result(self, run_id: int) -> None:
        return None


def run(args: argparse.Namespace) -> int:
    from lazytamp.domains.registry import PlanError, UnsupportedHook, load_document
    from lazytamp.server.commands.validate import read_json, unwrap_solution

    try:
        document = read_json(args.problem)
        if not isinstance(document, dict):
            raise ValueError(f"{args.problem}: a problem document is a JSON object")
        try:
            checked, plugin = load_document(document)
        except ValueError as exc:
            raise ValueError(f"{args.problem}: {exc}") from None
        plan = None if args.plan is None else unwrap_solution(read_json(args.plan), args.plan)
        actions = 0
        if plan is not None:
            try:
                actions = len(plugin.plan_motion(checked, plan).actions)
            except UnsupportedHook as exc:
                print(f"lazytamp view: {exc}: showing the problem alone", file=sys.stderr)
                plan = None
            except PlanError as exc:
                raise ValueError(f"{args.plan}: {exc}") from None
    except ValueError as exc:  # pydantic's ValidationError is one
        print(f"lazytamp view: {exc}", file=sys.stderr)
        return 2
    if not 0 <= args.port <= 65535:
        print(f"lazytamp view: --port must be in 0..65535, got {args.port}", file=sys.stderr)
        return 2
    from lazytamp.web.view.server import ViewServer, view_url

    plans = {} if plan is None else {PROBLEM_ID: plan}
    view = ViewServer(FileSource(document), args.port, plans=plans)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:  # from here on Ctrl-C stops the view cleanly, also while the lines below are printed
        print(f"3D view: {view_url(view.host, view.port, 'problem', PROBLEM_ID)}", flush=True)
        if plan is not None:
            print(f"plan: {actions} actions, played back in the view's panel", flush=True)
        stop.wait()
    except KeyboardInterrupt:
        pass
    finally:
        view.stop()
    return 0
