"""The ``lazytamp`` command: one sub-command per module in ``lazytamp.server.commands``.

Each module in ``COMMANDS`` defines ``add_arguments(parser)`` and
``run(args) -> int`` (the exit code) and a one-line ``HELP``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = ["plan", "solve", "generate", "validate", "serve", "submit", "runs"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lazytamp", description="LAZY task and motion planning workbench"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"lazytamp.server.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"lazytamp.server.commands.{name}":
                raise
            continue
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args._run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
