"""``lazytamp submit``: post a batch of runs (problems x configs x seeds) to a running server
and show a progress bar until the batch ends."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

HELP = "submit a batch of runs to a running server and follow it to the end"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "problems",
        nargs="+",
        help="problem ids on the server, or JSON files (one document or a list) to upload first",
    )
    parser.add_argument(
        "--config",
        action="append",
        default=None,
        help="solver configuration: JSON text, a JSON file or the name of a named configuration"
        " (beam1, search-only, ...; repeatable; default {} = LAZY(A*, h_add))",
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="seeds (default 0)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="seconds per run")
    parser.add_argument(
        "--server",
        default=None,
        help="server URL (default $LAZYTAMP_SERVER or http://127.0.0.1:8000)",
    )
    parser.add_argument("--no-wait", action="store_true", help="print the batch id and return")
    parser.add_argument("--poll", type=float, default=0.5, help="seconds between progress polls")


def _load_json(text: str, what: str) -> Any:
    path = Path(text)
    try:
        if path.suffix == ".json" or path.exists():
            return json.loads(path.read_text())
        return json.loads(text)
    except OSError as exc:
        raise ValueError(f"{what}: cannot read {text}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"{what}: {text}:{exc.lineno}:{exc.colno}: malformed JSON: {exc.msg}"
        ) from None


def _load_config(text: str) -> Any:
    """A ``--config``: a JSON object (text or file), or a bare name, sent as it is (the server
    knows the named configurations and refuses an unknown name, naming the field)."""
    if not text.lstrip().startswith("{") and text.isprintable() and not text.endswith(".json"):
        if not Path(text).exists():
            return text
    return _load_json(text, "--config")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from lazytamp.server.client import DEFAULT_SERVER, Client, ClientError

    try:
        configs = [_load_config(c) for c in (args.config or ["{}"])]
        for i, c in enumerate(configs):
            if not isinstance(c, (dict, str)):
                raise ValueError(
                    f"--config #{i + 1}: must be a JSON object or a name, got {type(c).__name__}"
                )
        uploads: list[tuple[str, Any]] = []
        ids: list[int | None] = []
        for item in args.problems:
            if item.isdigit():
                ids.append(int(item))
            else:
                data = _load_json(item, "problem")
                for doc in data if isinstance(data, list) else [data]:
                    uploads.append((item, doc))
                    ids.append(None)
    except ValueError as exc:
        print(f"lazytamp submit: {exc}", file=sys.stderr)
        return 2

    client = Client(args.server or DEFAULT_SERVER)
    try:
        uploaded = iter(uploads)
        problem_ids = []
        for pid in ids:
            if pid is None:
                source, doc = next(uploaded)
                try:
                    pid = client.post("/problems", doc)["id"]
                except ClientError as exc:
                    print(f"lazytamp submit: {source}: {exc}", file=sys.stderr)
                    return 2
            problem_ids.append(pid)
        try:
            reply = client.post(
                "/runs",
                {
                    "problems": problem_ids,
                    "configs": configs,
                    "seeds": args.seeds,
                    "time_limit": args.time_limit,
                },
            )
        except ClientError as exc:
            print(f"lazytamp submit: {exc}", file=sys.stderr)
            return 2
        batch, runs = reply["batch"], reply["runs"]
        print(f"batch {batch}: {len(runs)} runs (ids {runs[0]}..{runs[-1]})")
        if args.no_wait:
            return 0
        with tqdm(total=len(runs), unit="run", desc=f"batch {batch}") as bar:
            while True:
                summary = client.get(f"/batches/{batch}")
                bar.n = summary["done"]
                counts = summary["counts"]
                bar.set_postfix(
                    solved=counts["solved"],
                    failed=counts["failed"],
                    running=counts["running"],
                    refresh=False,
                )
                bar.refresh()
                if summary["finished"]:
                    break
                time.sleep(args.poll)
        median = summary["median_seconds"]
        print(
            f"batch {batch}: {counts['solved']}/{summary['total']} solved,"
            f" {counts['failed']} failed, {counts['cancelled']} cancelled,"
            f" {counts['interrupted']} interrupted; median planner time "
            + (f"{median:.3f} s" if median is not None else "-")
        )
        return 0
    except ClientError as exc:
        print(f"lazytamp submit: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("\nlazytamp submit: stopped following; the batch keeps running", file=sys.stderr)
        return 130
    finally:
        client.close()
