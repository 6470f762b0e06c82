"""The ``lazytamp`` command: one sub-command per module in ``lazytamp.server.commands``.

Each command module defines ``add_arguments(parser)``, ``run(args) -> int`` (the exit code)
and a one-line ``HELP``.  ``COMMANDS`` registers each by its import path, so ``lazytamp
solve ...`` imports the solve command only (``lazytamp --help`` lists them all, and so loads
them all).
"""

from __future__ import annotations

import argparse
import sys
from typing import Protocol

from lazytamp.planner.registry import Registry


class Command(Protocol):
    """A command module."""

    HELP: str

    def add_arguments(self, parser: argparse.ArgumentParser) -> None: ...

    def run(self, args: argparse.Namespace) -> int: ...


COMMANDS: Registry[Command] = Registry("command")
for _name in (
    "plan",
    "solve",
    "generate",
    "validate",
    "serve",
    "submit",
    "runs",
    "view",
    "policy",
    "evaluate",
    "db",
):
    COMMANDS.add_path(_name, f"lazytamp.server.commands:{_name}")


def _load(name: str) -> Command | None:
    """The command module ``name``; None when that module is not installed."""
    try:
        return COMMANDS.get(name)
    except ModuleNotFoundError as exc:
        if exc.name != f"lazytamp.server.commands.{name}":
            raise
        return None


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or of command ``only`` alone (loading only that one)."""
    parser = argparse.ArgumentParser(
        prog="lazytamp", description="LAZY task and motion planning workbench"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in [only] if only is not None else COMMANDS.names():
        command = _load(name)
        if command is None:
            continue
        p = sub.add_parser(name, help=command.HELP, description=command.HELP)
        command.add_arguments(p)
        p.set_defaults(_run=command.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    chosen = argv[0] if argv and argv[0] in COMMANDS else None
    args = build_parser(chosen).parse_args(argv)
    return int(args._run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
