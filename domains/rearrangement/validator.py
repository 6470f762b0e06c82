"""Replay validator for rearrangement plans: the rearrangement plugin's ``validate`` hook.

A LAZY solution (Algorithm 1) is only as good as its streams' geometry; this module checks a plan
document independently of the planner: it builds a FRESH pybullet world from the problem document
(its own Panda, table and box bodies, its own contact queries; no code shared with the planner's
collision checks) and replays the plan action by action:

* joint limits at every waypoint; consecutive segments continuous (each segment starts where the
  arm is);
* every segment collision-free at a fine resolution (straight joint-space interpolation with at
  most ``STEP`` rad per joint between checks): arm vs itself, the tables, the floor and every
  block at its current pose, and the held block vs everything;
  allowed contacts only: the held block with the hand and fingers; the hand and fingers with the
  block being grasped (pick's approach) or just released (place's retreat); the held block with
  the action's support during its approach and retreat (lifting off / setting down);
* the grasp consistent with the block: at the grasp (the end of the last empty-hand segment of a
  pick) FK of ``panda_grasptarget`` composed with the action's grasp must give the block's pose;
* the block released upright, at the action's pose, resting on its support: on the table top
  inside the table, or centred on the lower block, not in mid-air nor sunk into it;
* the final geometric state satisfies every goal fact.

The first violation is named, e.g. ``action 3 (place b2 red), segment 0 (transfer), waypoint 12:
arm link panda_link5 collides with table red``.  Actions and segments are numbered from 0 as in
the plan's JSON lists.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as pb
import pybullet_data

from lazytamp.domains.rearrangement.constants import (
    ARM_JOINTS,
    FINGER_JOINTS,
    FINGER_OPEN,
    GRASP_TARGET_LINK,
    JOINT_LOWER,
    JOINT_UPPER,
    PANDA_URDF,
    TABLE_NAMES,
)
from lazytamp.domains.rearrangement.document import (
    Block,
    RearrangementScene,
    blocks_interpenetrate,
    support_of,
)
from lazytamp.domains.rearrangement.plan_format import PlanAction, PlanDocument, Segment
from lazytamp.domains.registry import CheckedDocument, Verdict

STEP = 0.01  # rad: largest per-joint change between two collision checks
PEN_TOL = 1e-4  # m: penetration below which two bodies merely touch
SUPPORT_TOL = 2e-3  # m: penetration allowed between the held block and its support
CONT_TOL = 1e-4  # rad: largest jump between a segment's first waypoint and the arm's conf
LIMIT_TOL = 1e-6  # rad
POSE_TOL = 5e-3  # m: grasp / place pose consistency
ANGLE_TOL = 0.05  # rad
REST_TOL = 5e-3  # m: gap between a released block's bottom and its support's top
CENTRE_TOL = 0.01  # m: horizontal offset of a stacked block from its lower block

HAND_LINKS = frozenset({7, 8, 9, 10, 11})  # panda_link8, hand, fingers, grasp target
FLOOR = "floor"


class Violation(Exception):
    pass


# ------------------------------------------------------------------------- small rigid transforms


def _quat_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def _rot(q: tuple[float, ...]) -> np.ndarray:
    return np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)


def _angle(q1: tuple[float, ...], q2: tuple[float, ...]) -> float:
    d = abs(sum(a * b for a, b in zip(q1, q2, strict=True)))
    n = math.sqrt(sum(a * a for a in q1) * sum(b * b for b in q2))
    return 2 * math.acos(min(1.0, d / n))


Pose = tuple[tuple[float, float, float], tuple[float, float, float, float]]


def _pose(p: Sequence[float], q: Sequence[float]) -> Pose:
    """A pose from pybullet's position and quaternion sequences."""
    return (p[0], p[1], p[2]), (q[0], q[1], q[2], q[3])


def _mul(a: Pose, b: Pose) -> Pose:
    return _pose(*pb.multiplyTransforms(a[0], a[1], b[0], b[1]))


def _inv(a: Pose) -> Pose:
    return _pose(*pb.invertTransform(a[0], a[1]))


def _pose7(v: tuple[float, ...]) -> Pose:
    return (v[0], v[1], v[2]), (v[3], v[4], v[5], v[6])


# --------------------------------------------------------------------------------- replay world


@dataclass
class _State:
    poses: dict[str, Pose]
    conf: tuple[float, ...]
    held: str | None = None
    grasp: Pose | None = None  # held block in the grasp-target frame (as it actually is)
    finger: float = FINGER_OPEN
    checks: int = 0


class _ReplayWorld:
    """The validator's own pybullet world (one DIRECT client, closed by ``close``)."""

    def __init__(self, scene: RearrangementScene) -> None:
        self.cid = pb.connect(pb.DIRECT)
        c = self.cid
        path = os.path.join(pybullet_data.getDataPath(), PANDA_URDF)
        self.robot = pb.loadURDF(
            path, useFixedBase=True, flags=pb.URDF_USE_SELF_COLLISION, physicsClientId=c
        )
        # panda_link7 and the hand overlap by design; the two fingers may touch when closed
        pb.setCollisionFilterPair(self.robot, self.robot, 6, 8, 0, physicsClientId=c)
        pb.setCollisionFilterPair(self.robot, self.robot, 9, 10, 0, physicsClientId=c)
        self.link_names = {-1: "panda_link0"}
        for j in range(pb.getNumJoints(self.robot, physicsClientId=c)):
            self.link_names[j] = pb.getJointInfo(self.robot, j, physicsClientId=c)[12].decode()
        self.label: dict[int, str] = {}
        self.kind: dict[int, str] = {}
        floor_shape = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=[3, 3, 0.05], physicsClientId=c
        )
        self.floor = pb.createMultiBody(
            0, floor_shape, basePosition=[0, 0, -0.05], physicsClientId=c
        )
        self.label[self.floor] = "the floor"
        self.kind[self.floor] = FLOOR
        self.tables: dict[str, int] = {}
        for t in scene.tables:
            shape = pb.createCollisionShape(
                pb.GEOM_BOX,
                halfExtents=[t.size[0] / 2, t.size[1] / 2, t.thickness / 2],
                physicsClientId=c,
            )
            body = pb.createMultiBody(
                0,
                shape,
                basePosition=[*t.center_xy, t.top_z - t.thickness / 2],
                baseOrientation=_quat_from_yaw(t.yaw_angle),
                physicsClientId=c,
            )
            self.tables[t.name] = body
            self.label[body] = f"table {t.name}"
            self.kind[body] = t.name
        self.blocks: dict[str, int] = {}
        self.sizes: dict[str, tuple[float, float, float]] = {}
        for b in scene.blocks:
            shape = pb.createCollisionShape(
                pb.GEOM_BOX,
                halfExtents=[s / 2 for s in b.dims],
                physicsClientId=c,
            )
            # dynamic (mass > 0) so bullet reports their contacts with the static tables;
            # the simulation is never stepped, so nothing moves
            body = pb.createMultiBody(
                0.1,
                shape,
                basePosition=b.pose[:3],
                baseOrientation=_quat_from_yaw(b.pose[3]),
                physicsClientId=c,
            )
            self.blocks[b.name] = body
            self.sizes[b.name] = b.dims
            self.label[body] = f"block {b.name}"
            self.kind[body] = b.name

    def close(self) -> None:
        if self.cid >= 0:
            pb.disconnect(self.cid)
            self.cid = -1

    def set_conf(self, q: tuple[float, ...] | np.ndarray, finger: float) -> None:
        c = self.cid
        for j, v in zip(ARM_JOINTS, q, strict=True):
            pb.resetJointState(self.robot, j, float(v), physicsClientId=c)
        for j in FINGER_JOINTS:
            pb.resetJointState(self.robot, j, finger, physicsClientId=c)

    def grasp_target(self) -> Pose:
        ls = pb.getLinkState(
            self.robot, GRASP_TARGET_LINK, computeForwardKinematics=True, physicsClientId=self.cid
        )
        return _pose(ls[4], ls[5])

    def set_block(self, name: str, pose: Pose) -> None:
        pb.resetBasePositionAndOrientation(
            self.blocks[name], pose[0], pose[1], physicsClientId=self.cid
        )

    def contacts(self, held: str | None) -> list[tuple[int, int, int, int, float]]:
        """(bodyA, linkA, bodyB, linkB, distance) of every penetrating pair involving the robot or
        the held block."""
        c = self.cid
        pb.performCollisionDetection(physicsClientId=c)
        out = []
        pts = list(pb.getContactPoints(bodyA=self.robot, physicsClientId=c))
        if held is not None:
            pts += pb.getContactPoints(bodyA=self.blocks[held], physicsClientId=c)
        for p in pts:
            if p[8] < -PEN_TOL:
                out.append((p[1], p[3], p[2], p[4], p[8]))
        return out


# -------------------------------------------------------------------------------------- replay


class _Replay:
    def __init__(self, checked: CheckedDocument[RearrangementScene], plan: PlanDocument) -> None:
        self.scene = checked.scene
        self.goal = [list(f) for f in checked.goal]
        self.plan = plan
        self.world = _ReplayWorld(self.scene)
        self.state = _State(
            poses={
                b.name: ((b.pose[0], b.pose[1], b.pose[2]), _quat_from_yaw(b.pose[3]))
                for b in self.scene.blocks
            },
            conf=tuple(self.scene.arm.conf),
        )
        self.block_kind = {b.name: b.kind for b in self.scene.blocks}

    # ---- geometric state as document blocks (resting blocks only)
    def _blocks(self, exclude: str | None = None) -> list[Block]:
        out = []
        for b in self.scene.blocks:
            if b.name == exclude or b.name == self.state.held:
                continue
            (x, y, z), q = self.state.poses[b.name]
            out.append(b.model_copy(update={"pose": (x, y, z, _yaw(q))}))
        return out

    def _support(self, name: str) -> str | None:
        blocks = self._blocks()
        me = next((b for b in blocks if b.name == name), None)
        if me is None:
            return None
        return support_of(me, self.scene, REST_TOL, others=blocks)

    def _clear(self, name: str) -> str | None:
        """The block resting on ``name``, if any."""
        for b in self._blocks():
            if b.name != name and self._support(b.name) == name:
                return b.name
        return None

    def run(self) -> Verdict:
        try:
            for ai, act in enumerate(self.plan.actions):
                self._action(ai, act)
            self._goal()
        except Violation as v:
            text = str(v)
            ai = None
            if text.startswith("action "):
                ai = int(text.split()[1])
            return Verdict(False, text, ai, self.state.checks, len(self.plan.actions))
        finally:
            self.world.close()
        return Verdict(True, None, None, self.state.checks, len(self.plan.actions))

    def _action(self, ai: int, act: PlanAction) -> None:
        where = f"action {ai} ({act.label()})"
        block, support = act.args
        st = self.state
        if block not in self.block_kind:
            raise Violation(f"{where}: {block!r} is not a block of the problem")
        if support not in self.block_kind and support not in self.world.tables:
            raise Violation(f"{where}: {support!r} is neither a table nor a block of the problem")
        on_table = support in TABLE_NAMES
        if act.name in ("pick", "place") and not on_table:
            raise Violation(f"{where}: {act.name} needs a table, {support!r} is a block")
        if act.name in ("stack", "unstack") and on_table:
            raise Violation(f"{where}: {act.name} needs a lower block, {support!r} is a table")
        if block == support:
            raise Violation(f"{where}: a block cannot be its own support")
        picking = act.name in ("pick", "unstack")
        if picking:
            if st.held is not None:
                raise Violation(f"{where}: the hand already holds {st.held}")
            actual = self._support(block)
            if actual != support:
                raise Violation(
                    f"{where}: {block} rests on {actual or 'nothing'}, not on {support}"
                )
            above = self._clear(block)
            if above is not None:
                raise Violation(f"{where}: {above} rests on {block}, so {block} cannot be picked")
        else:
            if st.held != block:
                raise Violation(f"{where}: the hand holds {st.held or 'nothing'}, not {block}")
            if not on_table:
                above = self._clear(support)
                if above is not None:
                    raise Violation(f"{where}: {above} already rests on {support}")
        event_done = False
        for si, seg in enumerate(act.segments):
            sw = f"{where}, segment {si} ({seg.kind})"
            expected = st.held
            if seg.holding != expected:
                if picking and not event_done and expected is None and seg.holding == block:
                    self._grasp(where, act)
                elif not picking and not event_done and expected == block and seg.holding is None:
                    self._release(where, act)
                else:
                    raise Violation(
                        f"{sw}: the segment says it holds {seg.holding or 'nothing'} "
                        f"but the hand holds {expected or 'nothing'}"
                    )
                event_done = True
            if seg.holding is not None and seg.gripper != "closed":
                raise Violation(f"{sw}: holds {seg.holding} with the gripper open")
            if seg.holding is None:
                st.finger = FINGER_OPEN if seg.gripper == "open" else 0.0
            # the fingers may touch the block they close on (pick's approach) or open around
            # (place's retreat)
            grasping = (not event_done if picking else event_done) and seg.kind in (
                "approach",
                "retreat",
            )
            self._segment(sw, act, seg, grasp_phase=grasping)
        if not event_done:
            verb = "grasps" if picking else "releases"
            raise Violation(
                f"{where}: never {verb} {block} (no segment changes what the hand holds)"
            )

    def _segment(self, sw: str, act: PlanAction, seg: Segment, grasp_phase: bool) -> None:
        st = self.state
        path = np.asarray(seg.path, dtype=float)
        jump = np.abs(path[0] - np.asarray(st.conf))
        if jump.max() > CONT_TOL:
            j = int(jump.argmax())
            raise Violation(
                f"{sw}, waypoint 0: starts {jump[j]:.4f} rad away from the arm's configuration in "
                f"joint {j} (segments must join)"
            )
        lo, hi = np.asarray(JOINT_LOWER), np.asarray(JOINT_UPPER)
        for wi, q in enumerate(path):
            bad = np.nonzero((q < lo - LIMIT_TOL) | (q > hi + LIMIT_TOL))[0]
            if len(bad):
                j = int(bad[0])
                raise Violation(
                    f"{sw}, waypoint {wi}: joint {j} = {q[j]:.4f} is outside its limits "
                    f"[{lo[j]}, {hi[j]}]"
                )
        block, support = act.args
        near_support = seg.kind in ("approach", "retreat")
        self._check(f"{sw}, waypoint 0", path[0], block, support, near_support, grasp_phase)
        for wi in range(1, len(path)):
            a, b = path[wi - 1], path[wi]
            n = max(1, math.ceil(float(np.abs(b - a).max()) / STEP))
            for k in range(1, n + 1):
                q = a + (b - a) * (k / n)
                label = (
                    f"{sw}, waypoint {wi}"
                    if k == n
                    else f"{sw}, between waypoints {wi - 1} and {wi}"
                )
                self._check(label, q, block, support, near_support, grasp_phase)
        st.conf = tuple(float(v) for v in path[-1])

    def _check(
        self,
        label: str,
        q: np.ndarray,
        block: str,
        support: str,
        near_support: bool,
        grasp_phase: bool,
    ) -> None:
        st, w = self.state, self.world
        st.checks += 1
        w.set_conf(q, st.finger)
        if st.held is not None:
            w.set_block(st.held, self._held_pose())
        held_body = w.blocks[st.held] if st.held is not None else None
        for body_a, link_a, body_b, link_b, dist in w.contacts(st.held):
            if body_a == w.robot:
                if body_b == w.robot:
                    raise Violation(
                        f"{label}: self-collision between {w.link_names[link_a]} and "
                        f"{w.link_names[link_b]} ({-dist * 1000:.1f} mm)"
                    )
                if body_b == held_body and link_a in HAND_LINKS:
                    continue
                if grasp_phase and body_b == w.blocks.get(block) and link_a in HAND_LINKS:
                    continue  # the fingers closing on / opening around the block
                if body_b == w.floor and link_a in (-1, 0):
                    continue  # the arm's base stands on the floor
                who = w.link_names[link_a]
                what = f"held block {st.held}" if body_b == held_body else w.label[body_b]
                raise Violation(
                    f"{label}: arm link {who} collides with {what} ({-dist * 1000:.1f} mm deep)"
                )
            # body_a is the held block
            if body_b == w.robot:
                if link_b in HAND_LINKS:
                    continue
                raise Violation(
                    f"{label}: held block {st.held} collides with arm link "
                    f"{w.link_names[link_b]} ({-dist * 1000:.1f} mm deep)"
                )
            if near_support and w.kind.get(body_b) == support and dist >= -SUPPORT_TOL:
                continue
            raise Violation(
                f"{label}: held block {st.held} collides with {w.label[body_b]} "
                f"({-dist * 1000:.1f} mm deep)"
            )

    def _held_pose(self) -> Pose:
        """The held block's world pose at the arm's current conf (the actual grasp)."""
        assert self.state.grasp is not None  # only called while a block is held
        return _mul(self.world.grasp_target(), self.state.grasp)

    def _finger_width(self, name: str, grasp: Pose) -> float:
        """Half the held block's extent along the fingers' axis (the grasp-target y axis)."""
        r = _rot(grasp[1])
        sx, sy, sz = self.world.sizes[name]
        half = 0.5 * (abs(r[1, 0]) * sx + abs(r[1, 1]) * sy + abs(r[1, 2]) * sz)
        return min(FINGER_OPEN, float(half))

    def _grasp(self, where: str, act: PlanAction) -> None:
        st, w = self.state, self.world
        block = act.args[0]
        w.set_conf(st.conf, st.finger)
        gt = w.grasp_target()
        actual = st.poses[block]
        claimed = _mul(gt, _pose7(act.grasp))
        d = math.dist(claimed[0], actual[0])
        ang = _angle(claimed[1], actual[1])
        if d > POSE_TOL or ang > ANGLE_TOL:
            raise Violation(
                f"{where}: grasp inconsistent with {block}'s pose: FK(grasp conf) * grasp puts it "
                f"{d * 1000:.1f} mm / {ang:.3f} rad away from where it is"
            )
        d = math.dist(act.pose[:3], actual[0])
        ang = _angle(act.pose[3:], actual[1])
        if d > POSE_TOL or ang > ANGLE_TOL:
            raise Violation(
                f"{where}: the action's pose of {block} is {d * 1000:.1f} mm / {ang:.3f} rad away "
                f"from where {block} is"
            )
        st.held = block
        st.grasp = _mul(_inv(gt), actual)
        st.finger = self._finger_width(block, st.grasp)

    def _release(self, where: str, act: PlanAction) -> None:
        st, w = self.state, self.world
        block, support = act.args
        w.set_conf(st.conf, st.finger)
        pos, quat = self._held_pose()
        d = math.dist(act.pose[:3], pos)
        if d > POSE_TOL:
            raise Violation(
                f"{where}: {block} is released {d * 1000:.1f} mm away from the action's pose"
            )
        zaxis = _rot(quat)[:, 2]
        sizes = w.sizes[block]
        # a box resting on a face: any of its axes may point up
        up = int(np.argmax(np.abs(zaxis)))
        if abs(zaxis[up]) < math.cos(ANGLE_TOL):
            raise Violation(
                f"{where}: {block} is released tilted ({math.acos(abs(zaxis[up])):.3f} rad)"
            )
        if up != 2 and abs(sizes[up] - sizes[2]) > 1e-6:
            raise Violation(f"{where}: {block} is released lying on its side")
        half_h = sizes[2] / 2
        bottom = pos[2] - half_h
        if support in w.tables:
            t = self.scene.table(support)
            assert t is not None  # support is one of the world's tables
            top = t.top_z
            if not t.contains_xy(pos[0], pos[1]):
                raise Violation(
                    f"{where}: {block} is released at x={pos[0]:.3f}, y={pos[1]:.3f}, off table {support}"
                )
        else:
            lower = next(b for b in self._blocks(exclude=block) if b.name == support)
            top = lower.top
            off = math.hypot(pos[0] - lower.pose[0], pos[1] - lower.pose[1])
            if off > CENTRE_TOL:
                raise Violation(
                    f"{where}: {block} is released {off * 1000:.1f} mm off the centre of {support}"
                )
        gap = bottom - top
        if gap > REST_TOL:
            raise Violation(
                f"{where}: {block} is released in mid-air: its bottom at z={bottom:.3f} is "
                f"{gap * 1000:.1f} mm above {support}'s top"
            )
        if gap < -REST_TOL:
            raise Violation(f"{where}: {block} is released {-gap * 1000:.1f} mm inside {support}")
        # it settles on its support, upright
        yaw = _yaw(quat)
        st.poses[block] = ((pos[0], pos[1], top + half_h), _quat_from_yaw(yaw))
        w.set_block(block, st.poses[block])
        st.held = None
        st.grasp = None
        me = next(b for b in self._blocks() if b.name == block)
        for o in self._blocks(exclude=block):
            if blocks_interpenetrate(me, o, 1e-3):
                raise Violation(f"{where}: {block} is released into {o.name}")

    def _goal(self) -> None:
        for fact in self.goal:
            _, top, below = fact
            if self.state.held == top:
                raise Violation(f"goal {fact} not satisfied: {top} is still held")
            actual = self._support(top)
            if actual != below:
                raise Violation(f"goal {fact} not satisfied: {top} rests on {actual or 'nothing'}")


def _yaw(q: tuple[float, ...]) -> float:
    r = _rot(q)
    # the horizontal direction of whichever body axis is most horizontal-x-like
    up = int(np.argmax(np.abs(r[2, :])))
    ax = (up + 1) % 3
    return math.atan2(r[1, ax], r[0, ax])


def validate(checked: CheckedDocument[RearrangementScene], plan: PlanDocument) -> Verdict:
    """Replay ``plan`` on the checked problem in a fresh pybullet world; the first violation,
    if any."""
    return _Replay(checked, plan).run()
