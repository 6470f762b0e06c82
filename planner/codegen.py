"""Generated straight-line code: the one place where the planner turns Python source into functions.

Paper, Section "Lazy Stream Instantiation in Skeleton Search": expanding a skeleton node
evaluates, for every action schema, the same few conjunctions (the action's preconditions,
the antecedents of its universal preconditions, derived-predicate rules), substitutes the
same goal and effect templates and builds the computation-graph keys of the same stream
plans, at every node of the search tree.  The planner compiles each of them once to
straight-line Python (``lazytamp.planner.lazy.lifted``, ``lazytamp.planner.lazy.streams``,
``lazytamp.planner.lazy.skeleton``) and this module holds the mechanics they share:

* ``define`` / ``define_all``: compile a source under a recognisable file name
  (``<generated NAME>``, what tracebacks and profiles show) and execute it in a fresh scope
  holding only the names the caller passes, returning the functions it defines;
* emitters of source fragments: ``tuple_src`` (a tuple display), ``list_src``,
  ``fact_src`` (a ``(predicate, args)`` fact) and ``function_src`` (a function from its
  header and indented body lines).

Generators build a source from these, then ``define`` it; the generated code reads only the
names of its scope (and builtins), so what it may call is explicit at the call site.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

__all__ = ["define", "define_all", "fact_src", "function_src", "list_src", "tuple_src"]


def tuple_src(items: Iterable[str]) -> str:
    """A tuple display of the expressions ``items``: ``()``, ``(a,)``, ``(a, b,)``."""
    items = list(items)
    return f"({', '.join(items)}{',' if items else ''})"


def list_src(items: Iterable[str]) -> str:
    """A list display of the expressions ``items``: ``[a, b]``."""
    return f"[{', '.join(items)}]"


def fact_src(predicate: str, arg_srcs: Iterable[str]) -> str:
    """The expression of a fact ``(predicate, (arg, ...))`` whose arguments are ``arg_srcs``."""
    return f"({predicate!r}, {tuple_src(arg_srcs)})"


def function_src(header: str, body: Iterable[str]) -> str:
    """A function's source: ``header`` (``def f(x):``), then the ``body`` lines, each already
    indented, one per line."""
    return "\n".join([header, *body]) + "\n"


def define_all(
    source: str, names: Sequence[str], scope: Mapping[str, object] | None = None
) -> tuple[Callable[..., Any], ...]:
    """The functions ``names`` that ``source`` defines, executed in a fresh copy of ``scope``.

    ``scope`` holds every global name the generated code uses (the copy becomes the
    functions' globals; builtins stay reachable).  The code is compiled under the file name
    ``<generated NAMES>``.
    """
    namespace: dict[str, Any] = dict(scope) if scope else {}
    code = compile(source, f"<generated {' '.join(names)}>", "exec")
    exec(code, namespace)  # noqa: S102 - source built by the planner's own generators
    return tuple(namespace[n] for n in names)


def define(source: str, name: str, scope: Mapping[str, object] | None = None) -> Callable[..., Any]:
    """The function ``name`` that ``source`` defines (see ``define_all``)."""
    return define_all(source, (name,), scope)[0]
