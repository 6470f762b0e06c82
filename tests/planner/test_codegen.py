"""The planner's one code-generation module (lazytamp.planner.codegen): emitters and ``define``."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from lazytamp.planner import codegen
from lazytamp.planner.codegen import (
    define,
    define_all,
    fact_src,
    function_src,
    list_src,
    tuple_src,
)

PLANNER = Path(codegen.__file__).resolve().parent


def test_emitters():
    assert tuple_src([]) == "()"
    assert tuple_src(["a"]) == "(a,)"
    assert tuple_src(iter(["a", "b"])) == "(a, b,)"
    assert list_src([]) == "[]"
    assert list_src(["a", "b"]) == "[a, b]"
    assert fact_src("On", ["x", "'t'"]) == "('On', (x, 't',))"
    assert fact_src("handempty", []) == "('handempty', ())"
    assert function_src("def f(x):", ["    y = x", "    return y"]) == (
        "def f(x):\n    y = x\n    return y\n"
    )
    assert eval(tuple_src(["1", "2"])) == (1, 2)  # noqa: S307
    assert eval(fact_src("On", ["'a'"])) == ("On", ("a",))  # noqa: S307


def test_define_runs_in_its_own_copy_of_the_scope():
    scope = {"K": 3}
    f = define(function_src("def f(x):", ["    return (x, K)"]), "f", scope)
    assert f(1) == (1, 3)
    assert scope == {"K": 3}  # the caller's mapping is copied, not filled
    assert f.__code__.co_filename == "<generated f>"
    g = define(function_src("def g():", ["    return K"]), "g")
    with pytest.raises(NameError):
        g()  # only the names passed are visible (and builtins)
    assert define(function_src("def h(x):", ["    return len(x)"]), "h")([1, 2]) == 2


def test_define_all_returns_the_named_functions_of_one_source():
    src = function_src("def a():", ["    return b() + 1"]) + function_src(
        "def b():", ["    return N"]
    )
    fa, fb = define_all(src, ("a", "b"), {"N": 1})
    assert (fa(), fb()) == (2, 1)
    assert fa.__code__.co_filename == "<generated a b>"
    with pytest.raises(KeyError):
        define_all(src, ("c",))


def test_no_other_planner_module_execs_or_compiles_source():
    """``exec`` and ``compile`` are called in lazytamp.planner.codegen only."""
    offenders = []
    for path in sorted(PLANNER.rglob("*.py")):
        if path == PLANNER / "codegen.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in ("exec", "eval", "compile")
            ):
                offenders.append(f"{path.relative_to(PLANNER)}:{node.lineno} {node.func.id}")
    assert offenders == []
