"""PDDLStream's discrete_tamp example as a ``DomainPlugin``: documents -> problems, its hooks.

The domain's PDDL (``domain.pddl``, ``stream.pddl``: the example's predicates, actions, its
``Unsafe`` axiom over a negated test and its ``:rule``, written for this project) is read
through the PDDLStream entry point (``lazytamp.planner.pddlstream.to_problem``, known-value
binding on); ``build_from`` builds a document over another folder's pair of files of the same
formalism.  Scene and problems: ``scene.py``; samplers and the replay: ``world.py``.  No graph
encoding: the paper's policy (Section "Architecture and Training of the Skeleton Search
Policy") is trained on the paper's own domain.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import MappingProxyType

from lazytamp.domains.discrete_tamp import scene as problems
from lazytamp.domains.discrete_tamp.scene import Scene, check_goal, world_of
from lazytamp.domains.discrete_tamp.world import START, GridWorld, pddl_problem, replay
from lazytamp.domains.hooks import Drawing
from lazytamp.domains.pddlstream_port import PDDLStreamPort, PortFunctions
from lazytamp.domains.registry import CheckedDocument, GoalParameter, GoalPredicate, ObjectSource
from lazytamp.domains.toy2d import BLOCK_COLOUR, draw_box, draw_interval, goal_marker
from lazytamp.planner.pddlstream import to_problem
from lazytamp.planner.structs import PDDLStreamProblem

HERE = Path(__file__).resolve().parent
Checked = CheckedDocument[Scene]
BLOCK_SIZE = 0.8  # drawn width and height of a block in its unit cell
ROBOT_COLOUR = (0.3, 0.3, 0.3)


class DiscreteTamp(PDDLStreamPort[Scene, GridWorld]):
    name = problems.DOMAIN
    families = problems.FAMILIES
    folder = HERE
    scene_model = Scene
    functions = PortFunctions(check_goal, world_of, replay, problems.generate)
    goal_predicates = (
        GoalPredicate("holding", (GoalParameter("block", ("block",)),), "holding {0}"),
        GoalPredicate(
            "atpose",
            (GoalParameter("block", ("block",)), GoalParameter("cell", ("cell",))),
            "{0} at {1}",
        ),
    )
    object_types = MappingProxyType(
        {"block": (ObjectSource("blocks"),), "cell": (ObjectSource("cells"),)}
    )

    def build(self, checked: Checked, seed: int = 0) -> PDDLStreamProblem:
        """The problem over this domain's own PDDL files (its samplers draw nothing at random:
        ``seed`` seeds only the search)."""
        return self.build_from(checked, HERE)

    def build_from(self, checked: Checked, folder: Path) -> PDDLStreamProblem:
        """The problem over ``folder``'s ``domain.pddl`` and ``stream.pddl``."""
        world = world_of(checked)
        built = to_problem(pddl_problem(folder / "domain.pddl", folder / "stream.pddl", world))
        return dataclasses.replace(built, name=checked.name)

    def draw(self, checked: Checked) -> Drawing:
        """Named cells as flat boxes on the floor, blocks as boxes in their cells, the robot's
        hand at its start configuration; goal markers on the goal cells."""
        scene = checked.scene
        bodies = [draw_interval(c.name, c.x - 0.5, c.x + 0.5, "region") for c in scene.cells]
        size = BLOCK_SIZE
        bodies += [
            draw_box(b.name, b.x, 0.0, size, size, BLOCK_COLOUR, "block") for b in scene.blocks
        ]
        bodies.append(draw_box("robot", START[0], START[1], size, size / 2, ROBOT_COLOUR, "robot"))
        goals = []
        for f in checked.goal:
            cell = scene.cell(f[2]) if f[0].lower() == "atpose" else None
            if cell is not None:
                goals.append(goal_marker(f, cell.name, cell.x - 0.5, cell.x + 0.5))
        return Drawing(tuple(bodies), tuple(goals), title=checked.name)


PLUGIN = DiscreteTamp()
