"""``lazytamp solve PROBLEM.json``: solve a problem document with LAZY (Algorithm 1).

``--config NAME`` starts from a named configuration (``planner.configs.NAMED_CONFIGS``: one per
method of the paper's result tables, e.g. ``beam1``); the configuration flags given beside it
override its fields.  Prints the plan (one action per line with its bound values) and one statistics line;
``--json OUT`` writes the domain's solution document (the input of ``lazytamp validate``)
with status, statistics, configuration and seed under ``stats``.  Exit codes:
0 solved, 1 not solved (the reason is printed), 2 bad input (the message names the file
or the field).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

HELP = "solve a problem document (JSON) with LAZY"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from lazytamp.planner.configs import NAMED_CONFIGS
    from lazytamp.server.cli_options import add_model_arguments
    from lazytamp.server.models import LAZY_FIELDS, SolverConfig

    parser.add_argument("problem", help="problem document (JSON), e.g. a file of examples/")
    parser.add_argument(
        "--config",
        dest="name",
        choices=NAMED_CONFIGS.names(),
        default=argparse.SUPPRESS,
        metavar="NAME",
        help="start from a named configuration (the flags below override its fields): "
        + "; ".join(f"{n}: {NAMED_CONFIGS.get(n).description}" for n in NAMED_CONFIGS).replace(
            "%", "%%"
        ),
    )
    add_model_arguments(parser, SolverConfig, LAZY_FIELDS)
    parser.add_argument("--time-limit", type=float, default=60.0, metavar="S")
    parser.add_argument("--seed", type=int, default=0, metavar="N")
    parser.add_argument(
        "--json",
        default=None,
        metavar="OUT",
        help="write the solution document (what `lazytamp validate` reads) with status and "
        "statistics under 'stats'; when unsolved, the status, message and statistics",
    )
    parser.add_argument(
        "--values", action="store_true", help="also print the bound values of each action"
    )


def _error(message: str) -> int:
    print(f"lazytamp solve: {message}", file=sys.stderr)
    return 2


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    return str(value)


def run(args: argparse.Namespace) -> int:
    from lazytamp.domains.solve import DocumentError, solve_document
    from lazytamp.planner.events import to_jsonable
    from lazytamp.server.cli_options import model_from_arguments
    from lazytamp.server.commands.arguments import input_problem, output_problem, time_limit_problem
    from lazytamp.server.models import LAZY_FIELDS, SolverConfig

    try:
        solver = model_from_arguments(SolverConfig, args, ("name", *LAZY_FIELDS))
        config = solver.lazy_config()
    except ValueError as exc:
        return _error(str(exc))
    path = Path(args.problem)
    problems = [time_limit_problem(args.time_limit), input_problem(path)]
    if args.json:
        problems.append(output_problem(args.json))
    for why in problems:
        if why is not None:
            return _error(why)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        return _error(f"{path}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}")
    except (OSError, UnicodeDecodeError) as exc:
        return _error(f"{path}: cannot read: {exc}")
    try:
        result, solution = solve_document(data, config, seed=args.seed, time_limit=args.time_limit)
    except DocumentError as exc:
        return _error(f"{path}: {exc}")
    s = result.stats
    if result.plan is not None:
        for a in result.plan:
            values = ""
            if args.values:  # symbols are already printed as arguments
                values = " ".join(
                    f"{k}={_fmt(v)}" for k, v in a.values.items() if not isinstance(v, str)
                )
            print(f"({' '.join((a.name, *a.args))})" + (f"  {values}" if values else ""))
    else:
        print(f"not solved ({result.status}): {result.message}")
    print(
        f"status={result.status} skeletons={s.skeletons} expansions={s.expansions} "
        f"generated={s.generated} stream_evaluations={s.stream_evaluations} "
        f"search={s.search_seconds:.3f}s refine={s.refine_seconds:.3f}s total={s.total_seconds:.3f}s"
    )
    if args.json:
        run_info = {
            "status": result.status,
            "message": result.message,
            **to_jsonable(vars(s)),
            "config": to_jsonable(asdict(config)),
            "config_name": solver.name,
            "seed": args.seed,
        }
        if solution is not None:
            out = dict(solution)
            out["stats"] = {**(out.get("stats") or {}), **run_info}
        else:
            out = {"status": result.status, "message": result.message, "stats": run_info}
        try:
            Path(args.json).write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
        except OSError as exc:
            return _error(f"cannot write {args.json}: {exc}")
    return 0 if result.solved else 1
