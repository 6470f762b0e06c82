"""What the rearrangement domain's planner events mean in a 3-D view (the plugin's
``bodies_of_stream``, ``ghosts_of_stream`` and ``moved_by_action`` hooks; paper, Section
"Experimental Results": a Panda arm moving blocks between four tables).

Stream values arrive as the event stream carries them (``lazytamp.planner.events.to_jsonable``):
a block or table is its name, a pose is ``repr(Pose)`` ("Pose(pos=(x, y, z), quat=(...))") or
its 7-list, a grasp ``{"pose", "k"}``, a conf its 7 joint values, a trajectory its segments
(``{"kind", "holding", "gripper", "path"}``).  Sampled placements become ghost blocks, IK
solutions ghost arms (forward kinematics in a robot-only pybullet world, one per process,
behind a lock), planned motions the path of the grasp target along the trajectory's waypoints,
joint-space interpolated.  A solved plan plays back from its plan document (``plan_format``):
each segment's waypoints with the fingers open (``FINGER_OPEN``) or closed on the held block,
the held block placed by forward kinematics of the grasp target and the action's grasp.
"""

from __future__ import annotations

import math
import re
import threading
from collections.abc import Sequence
from typing import Any

import pybullet as pb

from lazytamp.domains.hooks import Quat, Vec3
from lazytamp.domains.rearrangement.constants import FINGER_OPEN, GRASP_TARGET_LINK, HAND_LINK
from lazytamp.domains.rearrangement.plan_format import load_plan
from lazytamp.domains.rearrangement.scene import Pose, World
from lazytamp.domains.view import (
    Ghost,
    GhostConf,
    GhostPath,
    GhostPose,
    MotionSegment,
    Move,
    PlanMotion,
)

ROBOT = "panda"  # the robot's body name in the plugin's Drawing
PLACEMENT_STREAMS = ("sample-table-place", "sample-block-place")
IK_STREAM = "inverse-kinematics"
MOTION_STREAMS = ("plan-pick-motion", "plan-place-motion")
# action -> the index of its support among the words of "(place b1 #o3 red ...)" (None: lifts)
MOVING_ACTIONS = {"place": 3, "stack": 3, "pick": None, "unstack": None}
MAX_PATH_POINTS = 64
JOINT_STEP = 0.15  # radians between interpolated points of a motion's end-effector path
_FLOAT = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_STICK_LINKS = (0, 1, 2, 3, 4, 5, 6, HAND_LINK, GRASP_TARGET_LINK)


def parse_pose(value: Any) -> tuple[Vec3, Quat] | None:
    """A pose as the event stream carries it (``repr(Pose)``, a 7-list or ``{"pos", "quat"}``):
    (position, quaternion x, y, z, w); None when the value is no pose."""
    if isinstance(value, dict) and "pos" in value and "quat" in value:
        nums = [*value["pos"], *value["quat"]]
    elif isinstance(value, str) and value.startswith("Pose("):
        nums = [float(x) for x in _FLOAT.findall(value)]
    elif isinstance(value, (list, tuple)):
        nums = list(value)
    else:
        return None
    if len(nums) != 7 or not all(isinstance(x, (int, float)) for x in nums):
        return None
    f = [float(x) for x in nums]
    return (f[0], f[1], f[2]), (f[3], f[4], f[5], f[6])


def parse_conf(value: Any) -> tuple[float, ...] | None:
    """Seven joint values, or None."""
    if isinstance(value, (list, tuple)) and len(value) == 7:
        if all(isinstance(x, (int, float)) for x in value):
            return tuple(float(x) for x in value)
    return None


class Kinematics:
    """Forward kinematics of the Panda for drawing (a robot-only world, thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._world: World | None = None

    def _links(self, q: Sequence[float], links: Sequence[int]) -> list[tuple[Vec3, Quat]]:
        if self._world is None:
            self._world = World()
        w = self._world
        w.set_conf(q)
        out = []
        for link in links:
            ls = pb.getLinkState(
                w.robot, link, computeForwardKinematics=1, physicsClientId=w.client
            )
            p, o = ls[4], ls[5]
            out.append(((p[0], p[1], p[2]), (o[0], o[1], o[2], o[3])))
        return out

    def conf(self, q: Sequence[float]) -> GhostConf:
        with self._lock:
            frames = self._links(q, _STICK_LINKS)
        links = ((0.0, 0.0, 0.0), *(p for p, _ in frames))
        return GhostConf(ROBOT, tuple(q), frames[-1], links)

    def path(self, confs: Sequence[Sequence[float]]) -> GhostPath:
        with self._lock:
            points = tuple(self._links(q, (GRASP_TARGET_LINK,))[0][0] for q in confs)
        return GhostPath(ROBOT, points)

    def held(self, q: Sequence[float], grasp: Pose) -> tuple[Vec3, Quat]:
        """The held block's world pose: the grasp target's pose at ``q`` times the grasp (the
        block's pose in the grasp-target frame)."""
        with self._lock:
            ((p, o),) = self._links(q, (GRASP_TARGET_LINK,))
        block = Pose(p, o).multiply(grasp)
        return block.pos, block.quat


KINEMATICS = Kinematics()
PLAY_SPEED = 1.0  # rad/s of the fastest joint when a plan plays at real speed


def interpolate_path(waypoints: Sequence[Sequence[float]]) -> list[tuple[float, ...]]:
    """Joint-space points along the waypoints, at most ``JOINT_STEP`` apart, thinned to
    ``MAX_PATH_POINTS`` (first and last kept)."""
    pts: list[tuple[float, ...]] = [tuple(waypoints[0])]
    for a, b in zip(waypoints, waypoints[1:], strict=False):
        steps = max(1, math.ceil(max(abs(y - x) for x, y in zip(a, b, strict=True)) / JOINT_STEP))
        pts += [
            tuple(x + (y - x) * i / steps for x, y in zip(a, b, strict=True))
            for i in range(1, steps + 1)
        ]
    if len(pts) > MAX_PATH_POINTS:
        stride = (len(pts) - 1) / (MAX_PATH_POINTS - 1)
        pts = [pts[round(i * stride)] for i in range(MAX_PATH_POINTS)]
    return pts


def trajectory_waypoints(value: Any) -> list[tuple[float, ...]]:
    """The joint waypoints of a trajectory's segments, in order (a joint shared by two segments
    once)."""
    out: list[tuple[float, ...]] = []
    if not isinstance(value, list):
        return out
    for seg in value:
        path = seg.get("path", []) if isinstance(seg, dict) else []
        for q in path:
            c = parse_conf(q)
            if c is not None and (not out or out[-1] != c):
                out.append(c)
    return out


def ghosts(
    bodies: set[str], stream: str, inputs: Sequence[Any], outputs: Sequence[Any]
) -> tuple[Ghost, ...]:
    """The ghosts of one successful evaluation (``bodies``: the scene's block names)."""
    if stream in PLACEMENT_STREAMS and outputs and inputs and inputs[0] in bodies:
        pose = parse_pose(outputs[0])
        return () if pose is None else (GhostPose(str(inputs[0]), *pose),)
    if stream == IK_STREAM and len(outputs) == 2:
        q = parse_conf(outputs[1])
        return () if q is None else (KINEMATICS.conf(q),)
    if stream in MOTION_STREAMS and outputs:
        waypoints = trajectory_waypoints(outputs[0])
        if len(waypoints) < 2:
            return ()
        return (KINEMATICS.path(interpolate_path(waypoints)),)
    return ()


def moved_by_action(bodies: set[str], action: str) -> Move | None:
    """pick / unstack lift their block (target None); place / stack put it on their support."""
    words = action.strip("() ").split()
    if len(words) < 2 or words[0] not in MOVING_ACTIONS or words[1] not in bodies:
        return None
    index = MOVING_ACTIONS[words[0]]
    if index is None:
        return Move(words[1], None)
    target = words[index] if len(words) > index else None
    return Move(words[1], target if target in bodies else None)


def plan_motion(sizes: dict[str, tuple[float, float, float]], plan: Any) -> PlanMotion:
    """The plan document's actions as motion (``sizes``: each block's extents, for the width
    the fingers close to)."""
    doc = load_plan(plan)
    actions = []
    for action in doc.actions:
        grasp = Pose.from_list(action.grasp)
        block = action.args[0]
        closed = min(sizes.get(block, (2 * FINGER_OPEN,) * 3)[:2]) / 2
        segments = tuple(
            MotionSegment(
                ROBOT,
                tuple(tuple(float(x) for x in q) for q in seg.path),
                (FINGER_OPEN if seg.gripper == "open" else min(closed, FINGER_OPEN),),
                seg.holding,
                grasp if seg.holding else None,
            )
            for seg in action.segments
        )
        actions.append((action.label(), segments))
    return PlanMotion(tuple(actions), PLAY_SPEED)
