"""``lazytamp plan DOMAIN PROBLEM``: classical planning on a PDDL domain and problem.

Prints the plan in IPC format (one ``(action arg ...)`` per line), then one line of
statistics; ``--json OUT`` writes the same as JSON.  Exit codes: 0 solved, 1 no
plan (search exhausted or time limit, said which), 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from lazytamp.planner.heuristics import HEURISTICS
from lazytamp.planner.search import SEARCH_ROUTINES
from lazytamp.planner.search.priority import PRIORITIES

HELP = "classical planning on a PDDL domain and problem (IPC plan output)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("domain", help="PDDL domain file")
    parser.add_argument("problem", help="PDDL problem file")
    parser.add_argument("--search", choices=SEARCH_ROUTINES.names(), default="bfs")
    parser.add_argument("--beam-width", type=int, default=1, metavar="W")
    parser.add_argument("--priority", choices=PRIORITIES.names(), default="gbfs")
    parser.add_argument("--weight", type=float, default=2.0, help="w of wastar (g + w h)")
    parser.add_argument("--heuristic", choices=HEURISTICS.names(), default="hadd")
    parser.add_argument("--time-limit", type=float, default=None, metavar="S")
    parser.add_argument("--json", default=None, metavar="OUT", help="also write the result as JSON")


def _error(message: str) -> int:
    print(f"lazytamp plan: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    from lazytamp.planner.classical.grounding import ground
    from lazytamp.planner.classical.planning import search_task
    from lazytamp.planner.pddl import PDDLError, load_domain, load_problem
    from lazytamp.server.commands.arguments import input_problem, output_problem, time_limit_problem

    if args.beam_width < 1:
        return _error(f"--beam-width must be at least 1, got {args.beam_width}")
    problems = [time_limit_problem(args.time_limit)]
    problems += [input_problem(path) for path in (args.domain, args.problem)]
    if args.json:
        problems.append(output_problem(args.json))
    for problem in problems:
        if problem is not None:
            return _error(problem)
    start = time.perf_counter()
    try:
        domain = load_domain(args.domain)
        problem = load_problem(args.problem, domain)
        parsed = time.perf_counter()
        task = ground(domain, problem)
    except PDDLError as exc:
        return _error(str(exc))
    except (OSError, UnicodeDecodeError) as exc:
        return _error(f"cannot read input: {exc}")
    grounded = time.perf_counter()
    limit = None
    if args.time_limit is not None:
        limit = max(0.0, args.time_limit - (grounded - start))
    result = search_task(
        task,
        search=args.search,
        beam_width=args.beam_width,
        priority=args.priority,
        heuristic=args.heuristic,
        weight=args.weight,
        time_limit=limit,
    )
    if result.plan is not None:
        for step in result.plan:
            print(step)
    stats = {
        "status": result.status,
        "plan": result.plan,
        "plan_length": None if result.plan is None else len(result.plan),
        "cost": result.cost,
        "expansions": result.expansions,
        "generated": result.generated,
        "seconds": round(result.seconds, 6),
        "parse_seconds": round(parsed - start, 6),
        "ground_seconds": round(grounded - parsed, 6),
        "facts": task.num_facts,
        "operators": len(task.operators),
        "search": args.search,
        "beam_width": args.beam_width,
        "priority": args.priority,
        "heuristic": args.heuristic,
    }
    line = (
        f"; status {result.status}, expansions {result.expansions}, "
        f"generated {result.generated}, seconds {result.seconds:.3f}"
    )
    if result.plan is not None:
        line += f", length {len(result.plan)}, cost {result.cost:g}"
    print(line)
    if result.plan is None:
        reason = "time limit reached" if result.status == "time-limit" else "search space exhausted"
        print(f"lazytamp plan: no plan found ({reason})", file=sys.stderr)
    if args.json:
        try:
            Path(args.json).write_text(json.dumps(stats, indent=2) + "\n")
        except OSError as exc:
            return _error(f"cannot write {args.json}: {exc}")
    return 0 if result.plan is not None else 1
