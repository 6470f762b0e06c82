"""PDDLStream's continuous_tamp example as a ``DomainPlugin``: documents -> problems, its hooks.

The domain's PDDL (``domain.pddl``, ``stream.pddl``: the example's predicates, actions and
streams, written for this project) is read through the PDDLStream entry point
(``lazytamp.planner.pddlstream.to_problem``, known-value binding on, as for every PDDLStream
problem); ``build_from`` builds a document over another folder's pair of files of the same
formalism.  Scene and problems: ``scene.py``; samplers and the geometric replay: ``world.py``.
No graph encoding: the paper's policy (Section "Architecture and Training of the Skeleton
Search Policy") is trained on the paper's own domain.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import MappingProxyType

from lazytamp.domains.continuous_tamp import scene as problems
from lazytamp.domains.continuous_tamp.scene import Scene, check_goal, world_of
from lazytamp.domains.continuous_tamp.world import LineWorld, pddl_problem, replay
from lazytamp.domains.hooks import Drawing, GoalMarker
from lazytamp.domains.pddlstream_port import PDDLStreamPort, PortFunctions
from lazytamp.domains.registry import CheckedDocument, GoalParameter, GoalPredicate, ObjectSource
from lazytamp.domains.toy2d import BLOCK_COLOUR, draw_box, draw_interval, goal_marker
from lazytamp.planner.pddlstream import to_problem
from lazytamp.planner.structs import PDDLStreamProblem

HERE = Path(__file__).resolve().parent
Checked = CheckedDocument[Scene]
ROBOT_COLOUR = (0.3, 0.3, 0.3)
ROBOT_SIZE = (1.0, 0.5)  # drawn width and height of a robot's gripper


class ContinuousTamp(PDDLStreamPort[Scene, LineWorld]):
    name = problems.DOMAIN
    families = problems.FAMILIES
    folder = HERE
    scene_model = Scene
    functions = PortFunctions(check_goal, world_of, replay, problems.generate)
    goal_predicates = (
        GoalPredicate(
            "in",
            (GoalParameter("block", ("block",)), GoalParameter("region", ("region",))),
            "{0} in {1}",
        ),
        GoalPredicate(
            "atpose",
            (GoalParameter("block", ("block",)), GoalParameter("pose", ("pose",))),
            "{0} at {1}",
        ),
        GoalPredicate("cooked", (GoalParameter("block", ("block",)),), "{0} cooked"),
    )
    object_types = MappingProxyType(
        {
            "block": (ObjectSource("blocks"),),
            "region": (ObjectSource("regions"),),
            "robot": (ObjectSource("robots"),),
            "pose": (ObjectSource("poses"),),
        }
    )

    def build(self, checked: Checked, seed: int = 0) -> PDDLStreamProblem:
        """The problem over this domain's own PDDL files."""
        return self.build_from(checked, HERE, seed)

    def build_from(self, checked: Checked, folder: Path, seed: int = 0) -> PDDLStreamProblem:
        """The problem over ``folder``'s ``domain.pddl`` and ``stream.pddl``."""
        world = world_of(checked)
        built = to_problem(
            pddl_problem(folder / "domain.pddl", folder / "stream.pddl", world, seed)
        )
        return dataclasses.replace(built, name=checked.name)

    def draw(self, checked: Checked) -> Drawing:
        """Regions as flat boxes on the floor, blocks as boxes, each robot's gripper as a box
        at its start configuration; goal markers on the goal regions and poses."""
        scene = checked.scene
        bodies = [draw_interval(r.name, r.lo, r.hi, "region") for r in scene.regions]
        bodies += [
            draw_box(b.name, b.x, 0.0, b.width, b.height, BLOCK_COLOUR, "block")
            for b in scene.blocks
        ]
        w, h = ROBOT_SIZE
        bodies += [draw_box(r.name, r.x, r.z, w, h, ROBOT_COLOUR, "robot") for r in scene.robots]
        goals: list[GoalMarker] = []
        widths = {b.name: b.width for b in scene.blocks}
        for f in checked.goal:
            head = f[0].lower()
            if head == "in":
                r = next(r for r in scene.regions if r.name == f[2])
                goals.append(goal_marker(f, r.name, r.lo, r.hi))
            elif head == "atpose":
                p = scene.pose(f[2])
                assert p is not None  # check_goal
                half = widths[f[1]] / 2
                goals.append(goal_marker(f, p.name, p.x - half, p.x + half))
        return Drawing(tuple(bodies), tuple(goals), title=checked.name)


PLUGIN = ContinuousTamp()
