"""What a domain's planner events mean in a 3-D view: plain data returned by the plugin's
``ghosts_of_stream``, ``moved_by_action``, ``plan_motion`` and ``held_pose`` hooks (``lazytamp.domains.registry.DomainPlugin``).

LAZY (paper, Algorithm 1) finds skeletons -- sequences of abstract actions whose continuous
parameters are stream outputs still to be sampled -- and refines them by evaluating the streams
of their certificate graph (Algorithm "Skeleton Refinement").  A live view draws each skeleton
as the moves its actions make (``Move``: this body goes onto that one) and each sampled value
where it lives: a sampled pose as a ghost of its body (``GhostPose``), a sampled robot
configuration as a ghost of the robot (``GhostConf``: its joints, its hand pose and the
positions of its links for a stick figure), a planned motion as the path of the end effector
(``GhostPath``).  Frames as in ``lazytamp.domains.hooks``: z-up, metres, quaternions
``(x, y, z, w)``; body and robot names are those of the domain's ``Drawing``.  A solved plan
plays back from the plugin's ``plan_motion`` (``PlanMotion``: each action's joint trajectory
segments, the gripper's state and the body held) and ``held_pose`` (where a held body is at a
conf).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lazytamp.domains.hooks import IDENTITY, Quat, Vec3


@dataclass(frozen=True)
class GhostPose:
    """Body ``body`` at a sampled pose."""

    body: str
    position: Vec3
    orientation: Quat = IDENTITY


@dataclass(frozen=True)
class GhostConf:
    """Robot ``robot`` at sampled joint values: ``hand`` is the end effector's pose
    (position, orientation); ``links`` the link origins from base to hand (may be empty)."""

    robot: str
    joints: tuple[float, ...]
    hand: tuple[Vec3, Quat]
    links: tuple[Vec3, ...] = ()


@dataclass(frozen=True)
class GhostPath:
    """The end effector's path along a planned motion of ``robot`` (at least two points)."""

    robot: str
    points: tuple[Vec3, ...]


Ghost = GhostPose | GhostConf | GhostPath


@dataclass(frozen=True)
class Move:
    """What one abstract action does to the scene: ``body`` is moved onto ``target`` (a body of
    the drawing), or picked up and held when ``target`` is None."""

    body: str
    target: str | None


@dataclass(frozen=True)
class MotionSegment:
    """One stretch of a plan's motion: ``robot`` follows the arm joint waypoints ``path`` with
    its other joints (the gripper's fingers) at ``fingers``; ``held`` is the body it carries
    (None: none) and ``grasp`` the domain's opaque grasp value, handed back to the plugin's
    ``held_pose`` to place the held body at a conf."""

    robot: str
    path: tuple[tuple[float, ...], ...]
    fingers: tuple[float, ...] = ()
    held: str | None = None
    grasp: Any = None


@dataclass(frozen=True)
class PlanMotion:
    """A solved plan as motion: per action its label and segments, in order; ``speed`` the
    fastest joint's speed (rad/s) at which the plan plays at real speed."""

    actions: tuple[tuple[str, tuple[MotionSegment, ...]], ...]
    speed: float = 1.0
