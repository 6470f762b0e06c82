"""``lazytamp runs [ID]``: list the runs on a running server, or show one run."""

from __future__ import annotations

import argparse
import json
import sys

HELP = "list runs on a running server, or show one run (status, statistics, plan)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("id", nargs="?", type=int, help="a run id: show that run")
    parser.add_argument("--status", help="only runs with this status")
    parser.add_argument("--batch", type=int, help="only runs of this batch")
    parser.add_argument("--problem", type=int, help="only runs of this problem")
    parser.add_argument("--limit", type=int, default=50)
    parser.add_argument("--offset", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print the server's JSON")
    parser.add_argument(
        "--server",
        default=None,
        help="server URL (default $LAZYTAMP_SERVER or http://127.0.0.1:8000)",
    )


def _fmt(v: object, width: int) -> str:
    if v is None:
        s = "-"
    elif isinstance(v, float):
        s = f"{v:.3f}"
    else:
        s = str(v)
    return s[:width].ljust(width)


def run(args: argparse.Namespace) -> int:
    from lazytamp.server.client import DEFAULT_SERVER, Client, ClientError

    client = Client(args.server or DEFAULT_SERVER)
    try:
        if args.id is not None:
            r = client.get(f"/runs/{args.id}")
            if args.json:
                print(json.dumps(r, indent=2))
                return 0
            print(
                f"run {r['id']} (batch {r['batch_id']}, problem {r['problem_id']}, seed {r['seed']})"
            )
            print(f"  status     {r['status']}  ({r['message'] or ''})")
            print(f"  config     {json.dumps(r['config'])}")
            print(
                f"  time       planner {_fmt(r['planner_seconds'], 10).strip()} s,"
                f" wall {_fmt(r['wall_seconds'], 10).strip()} s, limit {r['time_limit']} s"
            )
            if r.get("stats"):
                print(
                    "  stats      "
                    + ", ".join(f"{k}={_fmt(v, 12).strip()}" for k, v in r["stats"].items())
                )
            plan = r.get("plan")
            if plan:
                steps = plan
                if isinstance(plan, dict):
                    steps = plan.get("plan", plan.get("actions", []))
                print("  plan")
                for i, a in enumerate(steps if isinstance(steps, list) else []):
                    if isinstance(a, dict):
                        name = a.get("action", a.get("name", "?"))
                        text = " ".join([str(name), *map(str, a.get("args", []))])
                    else:
                        text = str(a)
                    print(f"    {i + 1:3d}. ({text})")
            return 0
        reply = client.get(
            "/runs",
            status=args.status,
            batch=args.batch,
            problem=args.problem,
            limit=args.limit,
            offset=args.offset,
        )
        if args.json:
            print(json.dumps(reply, indent=2))
            return 0
        cols = [
            ("id", 6),
            ("batch_id", 6),
            ("problem_id", 8),
            ("seed", 5),
            ("status", 10),
            ("planner_seconds", 9),
            ("message", 40),
        ]
        print(" ".join(_fmt(n.replace("_seconds", "_s").replace("_id", ""), w) for n, w in cols))
        for r in reply["runs"]:
            print(" ".join(_fmt(r.get(n), w) for n, w in cols))
        print(f"{len(reply['runs'])} of {reply['total']} runs")
        return 0
    except ClientError as exc:
        print(f"lazytamp runs: {exc}", file=sys.stderr)
        return 1
    finally:
        client.close()
