"""The rearrangement scene in pybullet: a Franka Panda at the origin, four tables, blocks (paper,
Section "Experimental Results").

The Panda from ``pybullet_data`` with a fixed base at the world origin, four
tables (top 0.40 x 0.75 m, 0.025 m thick, top at z = 0.325 m) and 0.045 m blocks / 0.045 x 0.045 x
0.10 m blockers.  The numbers live in ``constants.py`` (one home); this module owns the pybullet
side: ``World`` holds one DIRECT physics client (one per world, never shared across threads),
loads the arm with self-collision (``URDF_USE_SELF_COLLISION``, with the link-6 / hand pair
filtered out: they touch by construction, so otherwise every configuration collides), the tables and the blocks of a scene document, and sets / reads object poses.

Collision groups (used by ``collision.py``'s broadphase checks, ``performCollisionDetection``):
the arm collides with itself, the floor and the tables inflated by ``ARM_TABLE_MARGIN``; a held
block collides with the real table tops; movable blocks take part in no broadphase pair (they are
tested one at a time with ``getClosestPoints``, which ignores the groups).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pybullet as pb
import pybullet_data

from lazytamp.domains.rearrangement.constants import (
    ARM_JOINTS,
    BLOCK_SIZE,
    BLOCKER_SIZE,
    FINGER_JOINTS,
    FINGER_OPEN,
    GRASP_TARGET_LINK,
    HAND_LINK,
    JOINT_LOWER,
    JOINT_UPPER,
    NOMINAL_CONF,
    PANDA_URDF,
    START_CONF,
    TABLE_CENTERS,
    TABLE_NAMES,
    TABLE_SIZE,
    TABLE_THICKNESS,
    TABLE_TOP_Z,
    TABLE_YAWS,
)

__all__ = [
    "ARM_JOINTS",
    "BLOCK_SIZE",
    "BLOCKER_SIZE",
    "GRASP_TARGET_LINK",
    "JOINT_LOWER",
    "JOINT_UPPER",
    "NOMINAL_CONF",
    "TABLE_CENTERS",
    "TABLE_NAMES",
    "TABLE_SIZE",
    "TABLE_THICKNESS",
    "TABLE_TOP_Z",
    "TABLE_YAWS",
    "START_CONF",
    "Pose",
    "World",
]

ARM_TABLE_MARGIN = 0.005  # the arm keeps this clearance from table tops (validator steps are finer)
LINK6 = 6  # panda_link7: touches the hand by construction

GROUP_ARM = 1
GROUP_OBSTACLE = 2  # floor and inflated table tops (arm only)
GROUP_MOVABLE = 4  # blocks at rest: no broadphase pairs
GROUP_HELD = 8  # the held block
GROUP_TABLE_TOP = 16  # real table tops (held block only)

PARK_Z = -20.0  # where unused bodies wait, far below the floor
JointValues = Sequence[float] | npt.NDArray[Any]  # a configuration: 7 joint values in radians


@dataclass(frozen=True)
class Pose:
    """A rigid transform: position (x, y, z) and quaternion (qx, qy, qz, qw), pybullet's order."""

    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    @staticmethod
    def from_xyz_yaw(x: float, y: float, z: float, yaw: float) -> Pose:
        return Pose(
            (float(x), float(y), float(z)), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        )

    @staticmethod
    def of(pos: Sequence[float], quat: Sequence[float]) -> Pose:
        """A pose from a position and a quaternion sequence (pybullet's, numpy's)."""
        return Pose(
            (float(pos[0]), float(pos[1]), float(pos[2])),
            (float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])),
        )

    @staticmethod
    def from_list(v: Sequence[float]) -> Pose:
        return Pose.of(v[:3], v[3:7])

    def to_list(self) -> list[float]:
        return [*self.pos, *self.quat]

    def to_json(self) -> list[float]:
        """``to_list``: how the planner's events carry a pose (x, y, z, qx, qy, qz, qw)."""
        return self.to_list()

    def multiply(self, other: Pose) -> Pose:
        return Pose.of(*pb.multiplyTransforms(self.pos, self.quat, other.pos, other.quat))

    def inverse(self) -> Pose:
        return Pose.of(*pb.invertTransform(self.pos, self.quat))

    @property
    def yaw(self) -> float:
        x, y, z, w = self.quat
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    def distance(self, other: Pose) -> tuple[float, float]:
        """(position error in m, rotation angle in rad) between two poses."""
        dp = math.dist(self.pos, other.pos)
        dot = abs(sum(a * b for a, b in zip(self.quat, other.quat, strict=True)))
        return dp, 2 * math.acos(min(1.0, dot))


@dataclass(frozen=True)
class BlockInfo:
    name: str
    kind: str
    size: tuple[float, float, float]
    body: int


def _get(obj: Any, key: str, default: Any = None) -> Any:
    if isinstance(obj, dict):
        return obj.get(key, default)
    return getattr(obj, key, default)


def _disconnect(client: int) -> None:
    try:
        pb.disconnect(physicsClientId=client)
    except Exception:  # noqa: BLE001 - the client may already be gone at interpreter exit
        pass


class World:
    """One pybullet DIRECT client holding the arm, the floor, the tables and the blocks of a scene."""

    def __init__(self, scene: Any = None) -> None:
        self.client = pb.connect(pb.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, self.client)
        c = self.client
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
        self.robot = pb.loadURDF(
            PANDA_URDF,
            useFixedBase=True,
            flags=pb.URDF_USE_SELF_COLLISION,
            physicsClientId=c,
        )
        pb.setCollisionFilterPair(self.robot, self.robot, LINK6, HAND_LINK, 0, physicsClientId=c)
        for link in range(-1, pb.getNumJoints(self.robot, physicsClientId=c)):
            pb.setCollisionFilterGroupMask(
                self.robot, link, GROUP_ARM, GROUP_ARM | GROUP_OBSTACLE, physicsClientId=c
            )
        for j in FINGER_JOINTS:
            pb.resetJointState(self.robot, j, FINGER_OPEN, physicsClientId=c)
        self.lower = np.array(JOINT_LOWER)
        self.upper = np.array(JOINT_UPPER)
        # floor: a slab whose top is z = 0 (the arm's base stands on it)
        floor_shape = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=[3, 3, 0.05], physicsClientId=c
        )
        self.floor = pb.createMultiBody(
            0, floor_shape, basePosition=[0, 0, -0.05], physicsClientId=c
        )
        pb.setCollisionFilterGroupMask(self.floor, -1, GROUP_OBSTACLE, GROUP_ARM, physicsClientId=c)
        pb.setCollisionFilterPair(self.robot, self.floor, -1, -1, 0, physicsClientId=c)
        pb.setCollisionFilterPair(self.robot, self.floor, 0, -1, 0, physicsClientId=c)
        self.tables: dict[str, int] = {}  # real table tops
        self.table_info: dict[str, dict[str, Any]] = {}
        self._inflated: dict[str, int] = {}
        self.blocks: dict[str, BlockInfo] = {}
        self.held: str | None = None
        tables = _get(scene, "tables") if scene is not None else None
        if not tables:
            tables = [{"name": n} for n in TABLE_NAMES]
        for t in tables:
            self.add_table(
                _get(t, "name"),
                _get(t, "center"),
                _get(t, "yaw"),
                _get(t, "size"),
                _get(t, "thickness"),
                _get(t, "top_z"),
            )
        for b in _get(scene, "blocks", []) or [] if scene is not None else []:
            size = _get(b, "size")
            kind = _get(b, "kind", "block") or "block"
            if size is None:
                size = BLOCK_SIZE if kind == "block" else BLOCKER_SIZE
            pose = _get(b, "pose")
            self.add_block(_get(b, "name"), kind, tuple(size), Pose.from_xyz_yaw(*pose))
        arm = _get(scene, "arm") if scene is not None else None
        conf = _get(arm, "conf") if arm is not None else None
        self.initial_conf = np.array(conf if conf is not None else START_CONF, dtype=float)
        self.set_conf(self.initial_conf)

    # ------------------------------------------------------------------ building
    def add_table(
        self,
        name: str,
        center: Sequence[float] | None = None,
        yaw: float | None = None,
        size: Sequence[float] | None = None,
        thickness: float | None = None,
        top_z: float | None = None,
    ) -> int:
        c = self.client
        center = tuple(center) if center is not None else TABLE_CENTERS[name]
        yaw = float(yaw) if yaw is not None else TABLE_YAWS[name]
        size = tuple(size) if size is not None else TABLE_SIZE
        thickness = float(thickness) if thickness is not None else TABLE_THICKNESS
        top_z = float(top_z) if top_z is not None else TABLE_TOP_Z
        quat = pb.getQuaternionFromEuler([0, 0, yaw])
        pos = [center[0], center[1], top_z - thickness / 2]
        half = [size[0] / 2, size[1] / 2, thickness / 2]
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        body = pb.createMultiBody(
            0, shape, basePosition=pos, baseOrientation=quat, physicsClientId=c
        )
        pb.setCollisionFilterGroupMask(body, -1, GROUP_TABLE_TOP, GROUP_HELD, physicsClientId=c)
        m = ARM_TABLE_MARGIN
        inflated = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=[h + m for h in half], physicsClientId=c
        )
        ibody = pb.createMultiBody(
            0, inflated, basePosition=pos, baseOrientation=quat, physicsClientId=c
        )
        pb.setCollisionFilterGroupMask(ibody, -1, GROUP_OBSTACLE, GROUP_ARM, physicsClientId=c)
        self.tables[name] = body
        self._inflated[name] = ibody
        self.table_info[name] = {
            "center": center,
            "yaw": yaw,
            "size": size,
            "thickness": thickness,
            "top_z": top_z,
        }
        return int(body)

    def add_block(
        self, name: str, kind: str, size: tuple[float, float, float], pose: Pose
    ) -> BlockInfo:
        c = self.client
        shape = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=[s / 2 for s in size], physicsClientId=c
        )
        # mass > 0: static-static pairs are never tested by pybullet's broadphase
        body = pb.createMultiBody(
            0.1, shape, basePosition=pose.pos, baseOrientation=pose.quat, physicsClientId=c
        )
        pb.setCollisionFilterGroupMask(body, -1, GROUP_MOVABLE, 0, physicsClientId=c)
        info = BlockInfo(name, kind, (float(size[0]), float(size[1]), float(size[2])), body)
        self.blocks[name] = info
        return info

    def close(self) -> None:
        self._finalizer()

    # ------------------------------------------------------------------ arm
    def set_conf(self, q: Iterable[float]) -> None:
        pb.resetJointStatesMultiDof(
            self.robot,
            ARM_JOINTS,
            [[float(x)] for x in q],
            physicsClientId=self.client,
        )

    def get_conf(self) -> np.ndarray:
        states = pb.getJointStates(self.robot, ARM_JOINTS, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def within_limits(self, q: JointValues, tol: float = 1e-9) -> bool:
        a = np.asarray(q)
        return bool(np.all(a >= self.lower - tol) and np.all(a <= self.upper + tol))

    def ee_pose(self) -> Pose:
        """World pose of ``panda_grasptarget`` at the current joint values."""
        ls = pb.getLinkState(
            self.robot, GRASP_TARGET_LINK, computeForwardKinematics=1, physicsClientId=self.client
        )
        return Pose.of(ls[4], ls[5])

    # ------------------------------------------------------------------ objects
    def set_pose(self, name: str, pose: Pose) -> None:
        pb.resetBasePositionAndOrientation(
            self.blocks[name].body, pose.pos, pose.quat, physicsClientId=self.client
        )

    def get_pose(self, name: str) -> Pose:
        p, q = pb.getBasePositionAndOrientation(self.blocks[name].body, physicsClientId=self.client)
        return Pose.of(p, q)

    def park(self, name: str) -> None:
        """Move a block far below the floor (out of every query)."""
        idx = list(self.blocks).index(name)
        self.set_pose(name, Pose((10.0 + idx, 0.0, PARK_Z)))

    def attach(self, name: str) -> None:
        """Make ``name`` the held block: it now collides with the real table tops."""
        if self.held is not None and self.held != name:
            self.detach()
        self.held = name
        pb.setCollisionFilterGroupMask(
            self.blocks[name].body, -1, GROUP_HELD, GROUP_TABLE_TOP, physicsClientId=self.client
        )

    def detach(self) -> None:
        if self.held is None:
            return
        pb.setCollisionFilterGroupMask(
            self.blocks[self.held].body, -1, GROUP_MOVABLE, 0, physicsClientId=self.client
        )
        self.held = None

    def aabb(self, body: int, link: int = -1) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = pb.getAABB(body, link, physicsClientId=self.client)
        return np.array(lo), np.array(hi)
