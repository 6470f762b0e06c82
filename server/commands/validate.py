"""``lazytamp validate PROBLEM.json PLAN.json``: replay a plan in a fresh simulator world.

Exit 0: the plan is valid; 1: invalid (the first violation is printed); 2: bad input (unreadable
or malformed files, a field named in the message, or a domain without a replay validator).
The validator of domain ``D`` is ``lazytamp.domains.D.validator.validate(doc, plan)`` (issue 4, deliverable 6).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Any

HELP = "replay a plan on a problem in a fresh simulator and report the first violation"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("problem", type=Path, help="problem document (JSON)")
    parser.add_argument(
        "plan", type=Path, help="plan document (JSON), e.g. from `lazytamp solve --json`"
    )


def read_json(path: Path) -> Any:
    """Parse a JSON file; ``ValueError`` naming file:line:col on bad input."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None


def unwrap_solution(data: Any, path: Path) -> Any:
    """Accept the output of ``lazytamp solve --json`` (status, stats, ..., solution) as well as a
    bare plan document."""
    if isinstance(data, dict) and "solution" in data and "actions" not in data:
        if data["solution"] is None:
            raise ValueError(
                f"{path}: solution: the result holds no plan (status {data.get('status')!r})"
            )
        return data["solution"]
    return data


def run(args: argparse.Namespace) -> int:
    from lazytamp.domains.registry import DOMAINS

    try:
        prob_data = read_json(args.problem)
        plan_data = read_json(args.plan)
        if not isinstance(prob_data, dict):
            raise ValueError(f"{args.problem}: a problem document is a JSON object")
        plan_data = unwrap_solution(plan_data, args.plan)
        domain = prob_data.get("domain")
        if not isinstance(domain, str) or domain not in DOMAINS:
            raise ValueError(
                f"{args.problem}: domain: {domain!r} is not an installed domain "
                f"({', '.join(sorted(DOMAINS))})"
            )
        if domain != "rearrangement":
            try:
                module = importlib.import_module(f"domains.{domain}.validator")
            except ModuleNotFoundError:
                raise ValueError(f"domain {domain!r} has no replay validator") from None
            if not all(hasattr(module, f) for f in ("load_problem", "load_plan", "validate")):
                raise ValueError(
                    f"domains.{domain}.validator lacks load_problem / load_plan / validate"
                )
            doc = module.load_problem(prob_data)
            plan = module.load_plan(plan_data)
            result = module.validate(doc, plan)
        else:
            from lazytamp.domains.rearrangement.document import DocumentError, load_problem
            from lazytamp.domains.rearrangement.plan_format import PlanFormatError, load_plan
            from lazytamp.domains.rearrangement.validator import validate

            try:
                doc, _ = load_problem(prob_data)
            except DocumentError as exc:
                raise ValueError(f"{args.problem}: {exc}") from None
            try:
                plan = load_plan(plan_data)
            except PlanFormatError as exc:
                raise ValueError(f"{args.plan}: {exc}") from None
            result = validate(doc, plan)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if result.valid:
        print(f"valid: {len(plan.actions)} actions, {result.checks} configurations checked")
        return 0
    print(f"invalid: {result.violation}")
    return 1
