"""Forward and inverse kinematics of the Panda's grasp-target frame (the ik stream: IK to the grasp
from the nominal rest posture q = [0, 0.55, 0, -1.45, 0, 1.58, 0]).

IK is pybullet's plain damped-least-squares IK (no null space: that variant stalls 1-2 mm from the
target, while the plain one converges to 0.01 mm in one or two rounds), 100 iterations,
reset-and-solve (reset the joints to the seed, solve, reset to the solution, solve again) from
the nominal rest posture first and then from random seeds; pybullet ignores joint limits, so the
result is wrapped into the limits where a 2 pi turn allows it, checked against them, and
verified by forward kinematics.  One attempt (one seed) takes about 0.5-1 ms.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb

from lazytamp.domains.rearrangement.constants import GRASP_TARGET_LINK, NOMINAL_CONF
from lazytamp.domains.rearrangement.scene import JointValues, Pose, World

POS_TOL = 5e-4  # metres
ANGLE_TOL = 5e-3  # radians
_REVOLUTE_WRAP = (0, 2, 4, 6)  # joints whose limits are symmetric about 0


def fk(world: World, q: JointValues) -> Pose:
    """World pose of ``panda_grasptarget`` at joint values ``q``."""
    world.set_conf(q)
    return world.ee_pose()


def _wrap_into_limits(world: World, q: np.ndarray) -> np.ndarray:
    q = q.copy()
    for j in _REVOLUTE_WRAP:
        if q[j] > world.upper[j]:
            q[j] -= 2 * math.pi
        elif q[j] < world.lower[j]:
            q[j] += 2 * math.pi
    return q


def ik_attempt(world: World, target: Pose, seed: JointValues, rounds: int = 3) -> np.ndarray | None:
    """One reset-and-solve IK attempt from ``seed``: joint values within limits reaching ``target``
    (verified by FK), or None."""
    q = np.asarray(seed, dtype=float)
    for _ in range(rounds):
        world.set_conf(q)
        sol = pb.calculateInverseKinematics(
            world.robot,
            GRASP_TARGET_LINK,
            target.pos,
            target.quat,
            maxNumIterations=100,
            residualThreshold=1e-6,
            physicsClientId=world.client,
        )
        q = np.array(sol[:7])
        world.set_conf(q)
        dp, da = world.ee_pose().distance(target)
        if dp < POS_TOL and da < ANGLE_TOL:
            q = _wrap_into_limits(world, q)
            if not world.within_limits(q):
                return None
            return q
    return None


def solve_ik(
    world: World,
    target: Pose,
    rng: np.random.Generator | None = None,
    *,
    seed_conf: JointValues | None = None,
    restarts: int = 4,
) -> np.ndarray | None:
    """IK to ``target``: first from ``seed_conf`` (default the nominal posture), then from
    ``restarts`` random seeds within the joint limits.  None when every attempt fails."""
    seeds: list[np.ndarray] = [np.asarray(seed_conf if seed_conf is not None else NOMINAL_CONF)]
    if rng is not None:
        seeds += [rng.uniform(world.lower, world.upper) for _ in range(restarts)]
    for s in seeds:
        q = ik_attempt(world, target, s)
        if q is not None:
            return q
    return None
