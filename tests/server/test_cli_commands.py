"""The ``lazytamp`` command table: a registry of import paths, so a command loads alone."""

from __future__ import annotations

import subprocess
import sys

import pytest

from lazytamp.server.cli import COMMANDS, build_parser, main


def test_every_command_is_registered_and_listed():
    assert COMMANDS.names() == [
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
    ]
    assert (
        "{plan,solve,generate,validate,serve,submit,runs,view,policy,evaluate,db}"
        in build_parser().format_help()
    )


def test_running_one_command_imports_no_other():
    script = (
        "import sys\n"
        "from lazytamp.server.cli import build_parser\n"
        "build_parser('solve').parse_args(['solve', 'x.json'])\n"
        "print(sorted(m for m in sys.modules if m.startswith('lazytamp.server.commands.')))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "['lazytamp.server.commands.solve']"


def test_an_unknown_command_lists_the_choices(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bogus"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'bogus'" in err and "'solve'" in err
