"""The package's dependency rules, checked on the source.

* ``lazytamp.planner`` is domain-independent: it imports nothing of the server, the store, the
  browser side or the domains, and no simulator, web or database library (paper, Section
  "Background: PDDL and PDDLStream": the planner sees a domain only through its PDDL, its stream
  declarations and its samplers).
* Only ``domains/`` names a domain: the server, the store, the browser side and the planner
  reach a domain through the plugin registry, never by its name.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN_IN_PLANNER = (
    "lazytamp.server",
    "lazytamp.db",
    "lazytamp.web",
    "lazytamp.domains",
    "pybullet",
    "pybullet_data",
    "viser",
    "fastapi",
    "starlette",
    "uvicorn",
    "sqlite3",
)


def _sources(folder: str) -> Iterator[Path]:
    yield from sorted((ROOT / folder).rglob("*.py"))


def _imports(tree: ast.AST) -> Iterator[tuple[int, str]]:
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module


def _forbidden(module: str) -> bool:
    return any(module == f or module.startswith(f + ".") for f in FORBIDDEN_IN_PLANNER)


def test_planner_sources_import_nothing_forbidden() -> None:
    bad = [
        f"{path.relative_to(ROOT)}:{lineno}: imports {module}"
        for path in _sources("planner")
        for lineno, module in _imports(ast.parse(path.read_text()))
        if _forbidden(module)
    ]
    assert not bad, "\n".join(bad)


def test_importing_the_whole_planner_loads_nothing_forbidden() -> None:
    """Every module of lazytamp.planner imported in a fresh interpreter: none of the forbidden
    packages ends up in ``sys.modules`` (this also catches imports made indirectly)."""
    modules = [
        "lazytamp." + ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        for p in _sources("planner")
    ]
    script = (
        "import importlib, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        f"bad = sorted(m for m in sys.modules if any(m == f or m.startswith(f + '.') "
        f"for f in {FORBIDDEN_IN_PLANNER!r}))\n"
        "print(','.join(bad))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "", f"importing lazytamp.planner loaded: {proc.stdout.strip()}"


def _domain_names() -> list[str]:
    """The domains: each folder of domains/ that holds a plugin module."""
    return sorted(p.parent.name for p in (ROOT / "domains").glob("*/plugin.py"))


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def _code_words(tree: ast.AST) -> Iterator[tuple[int, str]]:
    """Names, attributes, imported modules and string constants (not docstrings) of a module."""
    docs = _docstrings(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            yield node.lineno, node.id
        elif isinstance(node, ast.Attribute):
            yield node.lineno, node.attr
        elif (
            isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
        ):
            yield node.lineno, node.value
        elif isinstance(node, ast.arg):
            yield node.lineno, node.arg
        elif isinstance(node, ast.FunctionDef | ast.ClassDef | ast.AsyncFunctionDef):
            yield node.lineno, node.name
    yield from _imports(tree)


def test_no_module_outside_domains_names_a_domain() -> None:
    names = _domain_names()
    assert names, "no domain plugins found under domains/"
    word = re.compile(r"(?<![A-Za-z0-9])(" + "|".join(map(re.escape, names)) + r")(?![A-Za-z0-9])")
    bad = []
    for folder in ("planner", "server", "db", "web"):
        for path in _sources(folder):
            for lineno, text in _code_words(ast.parse(path.read_text())):
                m = word.search(text)
                if m:
                    bad.append(f"{path.relative_to(ROOT)}:{lineno}: names {m.group(1)!r}")
    assert not bad, "\n".join(sorted(set(bad)))


MAX_FUNCTION_LINES = 150


def test_no_function_is_longer_than_150_lines() -> None:
    """Long functions are split where the algorithm has its own steps."""
    long = []
    for folder in ("planner", "domains", "db", "server", "web", "bench"):
        for path in _sources(folder):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    lines = (node.end_lineno or node.lineno) - node.lineno + 1
                    if lines > MAX_FUNCTION_LINES:
                        long.append(
                            f"{path.relative_to(ROOT)}:{node.lineno}: {node.name} ({lines})"
                        )
    assert not long, "functions over 150 lines:\n" + "\n".join(long)
