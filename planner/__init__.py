"""lazytamp.planner: LAZY (the paper's Algorithm 1) and its parts, domain-independent.

PDDLStream's Python entry point is importable from here: ``PDDLProblem``, ``solve``,
``print_solution``, ``Solution``, ``PDDLStreamError`` and the sampler wrappers
(``from_gen_fn``, ``from_list_gen_fn``, ``from_fn``, ``from_test``, ...); the goal formulas
(``And``, ``Or``, ...) come from ``lazytamp.planner.pddlstream``.  They are loaded on first
use, so that importing a part of the planner (its types, its parser) does not load the search.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from lazytamp.planner.pddlstream import (
        PDDLProblem,
        PDDLStreamError,
        Solution,
        from_constant,
        from_fn,
        from_gen,
        from_gen_fn,
        from_list_fn,
        from_list_gen_fn,
        from_sampler,
        from_test,
        negate_test,
        print_solution,
        solve,
    )

__all__ = [
    "PDDLProblem",
    "PDDLStreamError",
    "Solution",
    "from_constant",
    "from_fn",
    "from_gen",
    "from_gen_fn",
    "from_list_fn",
    "from_list_gen_fn",
    "from_sampler",
    "from_test",
    "negate_test",
    "print_solution",
    "solve",
]


def __getattr__(name: str) -> Any:
    if name in __all__:
        return getattr(importlib.import_module("lazytamp.planner.pddlstream"), name)
    raise AttributeError(f"module 'lazytamp.planner' has no attribute {name!r}")
