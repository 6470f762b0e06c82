"""Domain-independent heuristics on delete relaxations: h_add, h_max, h_ff and goal count
(paper, Section "Skeleton Search Routines and their Priority Functions": A* with h_add).

``HEURISTICS`` names them; its entry is the relaxed kernel's mode (``MODE_ADD``,
``MODE_MAX``, ``MODE_FF``), or None for goal count, which needs no relaxation.  It lives
here, apart from the numba kernels of ``relaxed``, so that choosing a name (a command line's
choices) does not compile them.
"""

from lazytamp.planner.registry import Registry

MODE_ADD, MODE_MAX, MODE_FF = 0, 1, 2

HEURISTICS: Registry[int | None] = Registry("heuristic", fold_case=True)
HEURISTICS.add("hadd", MODE_ADD, aliases=("h_add", "add"))
HEURISTICS.add("hmax", MODE_MAX, aliases=("h_max", "max"))
HEURISTICS.add("hff", MODE_FF, aliases=("h_ff", "ff"))
HEURISTICS.add("goalcount", None, aliases=("goal-count", "goal_count"))

__all__ = ["HEURISTICS", "MODE_ADD", "MODE_FF", "MODE_MAX"]
