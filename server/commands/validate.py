"""``lazytamp validate PROBLEM.json PLAN.json``: replay a plan in a fresh simulator world.

Exit 0: the plan is valid; 1: invalid (the first violation is printed); 2: bad input (unreadable
or malformed files, a field named in the message, or a domain without a replay validator).
The problem's domain plugin checks the document and replays the plan (``DomainPlugin.validate``).
"""

from __future__ import annotations

import argparse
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
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{path}: not a JSON text file (byte 0x{exc.object[exc.start]:02x} at offset "
            f"{exc.start} is not UTF-8)"
        ) from None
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


def check_plan_is_for(plan: Any, problem: dict[str, Any], plan_path: Path) -> None:
    """A plan document that names its problem (``problem``) or domain (``domain``) must name
    the problem document's (``name``, ``domain``): a plan made for another problem is refused as such, rather than
    replayed into a violation; ``ValueError`` naming both."""
    if not isinstance(plan, dict):
        return
    for field, ours in (("domain", problem.get("domain")), ("problem", problem.get("name"))):
        theirs = plan.get(field)
        if isinstance(theirs, str) and isinstance(ours, str) and theirs != ours:
            raise ValueError(f"{plan_path}: {field}: this plan is for {theirs!r}, not {ours!r}")


def run(args: argparse.Namespace) -> int:
    from lazytamp.domains.registry import PlanError
    from lazytamp.domains.solve import load

    try:
        prob_data = read_json(args.problem)
        plan_data = read_json(args.plan)
        if not isinstance(prob_data, dict):
            raise ValueError(f"{args.problem}: a problem document is a JSON object")
        plan_data = unwrap_solution(plan_data, args.plan)
        check_plan_is_for(plan_data, prob_data, args.plan)
        try:
            checked, plugin = load(prob_data)
        except ValueError as exc:
            raise ValueError(f"{args.problem}: {exc}") from None
        try:
            verdict = plugin.validate(checked, plan_data)
        except PlanError as exc:
            raise ValueError(f"{args.plan}: {exc}") from None
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if verdict.valid:
        print(f"valid: {verdict.actions} actions, {verdict.checks} configurations checked")
        return 0
    print(f"invalid: {verdict.violation}")
    return 1
