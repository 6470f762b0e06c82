"""Conservative boxes around the arm's links at many confs at once, from forward kinematics in
numpy: the bounding-box prefilter of the per-object collision tests (``collision.py``) asks
pybullet for a link's box only at the confs where this bound comes near the object.

Forward kinematics: every link's frame is its parent's times a constant transform times the
rotation of its joint (the fingers are prismatic but stay open in a planning world, so their
joints count as fixed); the constants are read from pybullet at one conf.

The bound: pybullet (Bullet) gives a link's world box as its collision shape's local box moved
by the link's transform, ``c_w +- (|R| h + t)`` with ``c_w`` the local box's centre in the world
frame, ``R`` the shape's rotation, ``h`` its local half extents and ``t >= 0`` a padding the
same on every axis.  ``c_w`` is a point fixed in the link's frame, so it follows from the
kinematics.  Each row of ``R`` has unit length, so ``(|R| h)_i <= |h|``; and ``|R| h >= |R h|``
componentwise gives ``|h| <= |(|R| h)| <= |e|`` for the half extents ``e = |R| h + t`` seen at
any conf, while ``t <= min_i e_i``.  So at every conf the box lies within ``c_w +- r`` with
``r = |e| + min_i e_i`` for ``e`` read at any one conf (the smallest over a few confs is kept).
Tighter, and used where it fits: ``h`` and ``t`` solved from the boxes read at a few confs
(least squares over ``e = |R| h + t``, ``R`` the link's rotation: the shapes of the Panda's
links sit unrotated in their frames); when they reproduce every box read to within
``FIT_TOL``, the bound is ``c_w +- (|R| h + t)`` padded by the misfit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from lazytamp.domains.rearrangement.constants import ARM_JOINTS

FIT_TOL = 1e-5  # m: the largest misfit of a link's box model still used as its bound
SLACK = 1e-4  # m: added to every radius; the kinematics agree with pybullet to about 3e-7


def matrix(pos: tuple[float, ...], quat: tuple[float, ...]) -> np.ndarray:
    """The 4 x 4 homogeneous matrix of a position and a quaternion (pybullet's order)."""
    m = np.eye(4)
    m[:3, :3] = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
    m[:3, 3] = pos
    return m


def _rotations(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(n, 4, 4) rotations by ``angles`` about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s = np.sin(angles)[:, None, None]
    c = np.cos(angles)[:, None, None]
    out = np.zeros((len(angles), 4, 4))
    out[:, :3, :3] = np.eye(3) + s * k + (1 - c) * (k @ k)
    out[:, 3, 3] = 1.0
    return out


@dataclass
class ArmBounds:
    """Forward kinematics and box radii of the links ``links`` (-1: the base) of one robot."""

    links: list[int]
    parents: list[int]  # per link, the index into ``links`` of its parent (-1: the world)
    joints: list[int]  # per link, its arm joint's index into the conf (-1: fixed)
    axes: np.ndarray  # (k, 3) joint axes in the link frames
    offsets: np.ndarray  # (k, 4, 4) constant transforms parent frame -> joint frame
    centres: np.ndarray  # (k, 3) centre of each link's box, in its frame
    halves: np.ndarray  # (k, 3) local half extents h (zero where the radius bound is used)
    pads: np.ndarray  # (k,) padding on every axis: t (or the radius), misfit and slack

    @staticmethod
    def of(robot: int, links: list[int], client: int, samples: np.ndarray) -> ArmBounds:
        """Read the kinematics at the robot's current conf and the radii at ``samples``
        (confs; the robot is left at the last)."""
        arm = {j: i for i, j in enumerate(ARM_JOINTS)}
        index = {link: i for i, link in enumerate(links)}
        q = np.array([s[0] for s in pb.getJointStates(robot, ARM_JOINTS, physicsClientId=client)])
        frames = [_frame(robot, link, client) for link in links]
        parents, joints, axes, offsets = [], [], [], []
        for i, link in enumerate(links):
            parent = -1 if link < 0 else pb.getJointInfo(robot, link, physicsClientId=client)[16]
            p = index[parent] if link >= 0 and parent in index else -1
            base = frames[p] if p >= 0 else np.eye(4)
            off = np.linalg.inv(base) @ frames[i]
            joint = arm.get(link, -1)
            axis = np.zeros(3)
            if joint >= 0:
                axis = np.array(pb.getJointInfo(robot, link, physicsClientId=client)[13], float)
                axis /= np.linalg.norm(axis)
                off = off @ np.linalg.inv(_rotations(axis, q[joint : joint + 1])[0])
            parents.append(p)
            joints.append(joint)
            axes.append(axis)
            offsets.append(off)
        bounds = ArmBounds(
            links,
            parents,
            joints,
            np.array(axes),
            np.array(offsets),
            np.zeros((len(links), 3)),
            np.zeros((len(links), 3)),
            np.zeros(len(links)),
        )
        bounds._fit(robot, client, samples)
        return bounds

    def _fit(self, robot: int, client: int, samples: np.ndarray) -> None:
        """Centres and half extents from the pybullet boxes at ``samples``: ``h`` and ``t`` of
        the module docstring fitted by least squares when they reproduce every box read to
        within ``FIT_TOL`` (then the bound is that box, padded by the misfit), else the radius
        bound ``|e| + min_i e_i``."""
        frames = self.frames(samples)
        k = len(self.links)
        read = np.empty((len(samples), k, 2, 3))
        for n, row in enumerate(np.asarray(samples, dtype=float).tolist()):
            pb.resetJointStatesMultiDof(
                robot, ARM_JOINTS, [[v] for v in row], physicsClientId=client
            )
            read[n] = [pb.getAABB(robot, link, physicsClientId=client) for link in self.links]
        rot, origin = frames[:, :, :3, :3], frames[:, :, :3, 3]
        centre = read.mean(axis=2)  # (n, k, 3)
        e = (read[:, :, 1] - read[:, :, 0]) / 2
        local = np.einsum("nkji,nkj->nki", rot, centre - origin)  # rot^T (centre - origin)
        self.centres = local[0].copy()
        drift = np.linalg.norm(local - self.centres, axis=2).max(axis=0)  # rounding only
        for i in range(k):
            a = np.concatenate(
                [np.abs(rot[:, i]).reshape(-1, 3), np.ones((3 * len(samples), 1))], axis=1
            )
            sol = np.linalg.lstsq(a, e[:, i].reshape(-1), rcond=None)[0]
            misfit = float(np.abs(a @ sol - e[:, i].reshape(-1)).max())
            if misfit < FIT_TOL and np.all(sol >= -FIT_TOL):
                self.halves[i] = sol[:3]
                self.pads[i] = sol[3] + misfit
            else:
                self.halves[i] = 0.0
                self.pads[i] = float((np.linalg.norm(e[:, i], axis=1) + e[:, i].min(axis=1)).min())
            self.pads[i] += drift[i] + SLACK

    def frames(self, confs: np.ndarray) -> np.ndarray:
        """(n, k, 4, 4) world frames of the links at ``confs`` (n, 7)."""
        confs = np.asarray(confs, dtype=float)
        n = len(confs)
        out = np.empty((n, len(self.links), 4, 4))
        for i in range(len(self.links)):
            m = (
                self.offsets[i]
                if self.parents[i] < 0
                else out[:, self.parents[i]] @ self.offsets[i]
            )
            if self.joints[i] >= 0:
                m = m @ _rotations(self.axes[i], confs[:, self.joints[i]])
            out[:, i] = m
        return out

    def boxes(self, confs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lo, hi) (n, k, 3) boxes holding each link's pybullet box at each conf, and the
        frames (as ``frames``)."""
        f = self.frames(confs)
        rot = f[:, :, :3, :3]
        centre = np.einsum("nkij,kj->nki", rot, self.centres) + f[:, :, :3, 3]
        half = np.einsum("nkij,kj->nki", np.abs(rot), self.halves) + self.pads[None, :, None]
        return centre - half, centre + half, f


def _frame(robot: int, link: int, client: int) -> np.ndarray:
    if link < 0:
        pos, quat = pb.getBasePositionAndOrientation(robot, physicsClientId=client)
        return matrix(pos, quat)
    ls = pb.getLinkState(robot, link, computeForwardKinematics=1, physicsClientId=client)
    return matrix(ls[4], ls[5])
