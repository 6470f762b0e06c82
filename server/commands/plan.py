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
from collections.abc import Mapping
from pathlib import Path
from typing import Any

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
    from lazytamp.planner.classical.planning import Phase, search_task
    from lazytamp.planner.deadline import Interrupted, time_limit_check
    from lazytamp.planner.pddl import PDDLError, load_domain, load_problem
    from lazytamp.server.commands.arguments import input_problem, output_problem, time_limit_problem

    if args.beam_width < 1:
        return _error(f"--beam-width must be at least 1, got {args.beam_width}")
    problems = [time_limit_problem(args.time_limit)]
    problems += [input_problem(path) for path in (args.domain, args.problem)]
    if args.json:
        problems.append(output_problem(args.json))
    for why in problems:
        if why is not None:
            return _error(why)
    start = time.perf_counter()
    # the time limit runs from here: parsing and grounding count against it
    should_stop = time_limit_check(args.time_limit, start)
    phase: Phase = "parsing"
    try:
        domain = load_domain(args.domain, should_stop=should_stop)
        problem = load_problem(args.problem, domain, should_stop=should_stop)
        parsed = time.perf_counter()
        phase = "grounding"
        task = ground(domain, problem, should_stop=should_stop)
    except Interrupted:
        return _out_of_time(args, phase, start)
    except PDDLError as exc:
        return _error(str(exc))
    except (OSError, UnicodeDecodeError) as exc:
        return _error(f"cannot read input: {exc}")
    grounded = time.perf_counter()
    result = search_task(
        task,
        search=args.search,
        beam_width=args.beam_width,
        priority=args.priority,
        heuristic=args.heuristic,
        weight=args.weight,
        should_stop=should_stop,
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
        reason = "search space exhausted"
        if result.status == "time-limit":
            reason = f"time limit reached during {result.phase or 'search'}"
        print(f"lazytamp plan: no plan found ({reason})", file=sys.stderr)
    stats["phase"] = result.phase
    return _write_json(args, stats, 0 if result.plan is not None else 1)


def _out_of_time(args: argparse.Namespace, phase: str, start: float) -> int:
    """Exit 1 for a time limit reached before the search (parsing or grounding)."""
    seconds = time.perf_counter() - start
    print(f"; status time-limit, during {phase}, seconds {seconds:.3f}")
    print(f"lazytamp plan: no plan found (time limit reached during {phase})", file=sys.stderr)
    stats = {"status": "time-limit", "phase": phase, "plan": None, "seconds": round(seconds, 6)}
    return _write_json(args, stats, 1)


def _write_json(args: argparse.Namespace, stats: Mapping[str, Any], code: int) -> int:
    if args.json:
        try:
            Path(args.json).write_text(json.dumps(stats, indent=2) + "\n")
        except OSError as exc:
            return _error(f"cannot write {args.json}: {exc}")
    return code
