"""The quality gates that the test command runs beside the tests: ruff's lint, ruff's format
check and mypy (strict on ``lazytamp.planner``, configured in pyproject.toml).

Each gate runs the tool from this interpreter's environment on the whole repository and fails
with the tool's own report, so a lint error, an unformatted file or a type error fails the
test command as a failing test does.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planner", "domains", "db", "server", "web")  # installed as lazytamp.<folder>
BIN = Path(sys.executable).parent


def _run(args: list[str], **kwargs: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600, **kwargs)


def _tool(name: str) -> str:
    path = BIN / name
    if not path.exists():
        pytest.fail(f"{name} is not installed in {BIN}: install the test extras (.[test])")
    return str(path)


def test_ruff_check() -> None:
    proc = _run([_tool("ruff"), "check", "--no-cache", "."])
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_ruff_format() -> None:
    proc = _run([_tool("ruff"), "format", "--check", "--no-cache", "."])
    assert proc.returncode == 0, "files need `ruff format`:\n" + proc.stdout + proc.stderr


def test_mypy() -> None:
    """mypy over the installed package names.  setuptools' editable install maps
    ``lazytamp.<folder>`` to the folders with an import hook that mypy cannot follow, so the
    check runs over a link tree ``.mypy_cache/links/lazytamp/<folder> -> <repo>/<folder>``
    (at a fixed place, so that mypy's incremental cache stays valid between runs)."""
    links = ROOT / ".mypy_cache" / "links"
    tree = links / "lazytamp"
    tree.mkdir(parents=True, exist_ok=True)
    for folder in PACKAGES:
        link = tree / folder
        if not (link.is_symlink() and link.resolve() == (ROOT / folder).resolve()):
            link.unlink(missing_ok=True)
            link.symlink_to(ROOT / folder, target_is_directory=True)
    env = dict(os.environ, MYPYPATH=str(links))
    proc = _run(
        [
            sys.executable,
            "-m",
            "mypy",
            "--config-file",
            str(ROOT / "pyproject.toml"),
            "--cache-dir",
            str(ROOT / ".mypy_cache"),
            "-p",
            "lazytamp",
        ],
        env=env,
    )
    report = (proc.stdout + proc.stderr).replace(str(tree) + os.sep, "")
    assert proc.returncode == 0, report


IGNORE = re.compile(r"#\s*type:\s*ignore\b(?P<rest>.*)$")
REASONED = re.compile(r"^\[[\w\-, ]+\]\s+#\s*\S")  # "[code]  # why"


def test_every_type_ignore_names_its_error_and_reason() -> None:
    """A ``# type: ignore`` outside the tests says which error it silences and why."""
    bare = []
    for folder in (*PACKAGES, "bench"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for lineno, line in enumerate(path.read_text().splitlines(), 1):
                m = IGNORE.search(line)
                if m and not REASONED.match(m.group("rest").strip()):
                    bare.append(f"{path.relative_to(ROOT)}:{lineno}: {line.strip()}")
    assert not bare, "type: ignore without [code]  # reason:\n" + "\n".join(bare)
