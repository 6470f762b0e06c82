"""IK to top grasps (nominal posture, joint limits, restarts) verified by FK; speed < 2 ms."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from lazytamp.domains.rearrangement.kinematics import POS_TOL, fk, ik_attempt, solve_ik
from lazytamp.domains.rearrangement.scene import NOMINAL_CONF, Pose, World


@pytest.fixture(scope="module")
def world() -> World:
    return World(None)


def down(yaw: float = 0.0) -> tuple[float, float, float, float]:
    # grasp target z axis pointing down, turned by yaw about the world z axis
    return Pose.from_xyz_yaw(0, 0, 0, yaw).multiply(Pose((0, 0, 0), (1.0, 0.0, 0.0, 0.0))).quat


@pytest.mark.parametrize("xy", [(0.6, 0.0), (0.0, 0.55), (-0.5, 0.2), (0.3, -0.55)])
def test_ik_reaches_top_grasps_verified_by_fk(world: World, xy: tuple[float, float]) -> None:
    target = Pose((xy[0], xy[1], 0.36), down(0.3))
    q = solve_ik(world, target, np.random.default_rng(0))
    assert q is not None
    assert world.within_limits(q)
    dp, da = fk(world, q).distance(target)
    assert dp < POS_TOL and da < 5e-3


def test_ik_fails_out_of_reach(world: World) -> None:
    target = Pose((1.4, 0.0, 0.36), down())
    assert solve_ik(world, target, np.random.default_rng(0)) is None


def test_ik_attempt_under_2ms(world: World) -> None:
    rng = np.random.default_rng(1)
    times = []
    for _ in range(40):
        x, y = rng.uniform(0.4, 0.65), rng.uniform(-0.3, 0.3)
        target = Pose((x, y, 0.37), down(rng.uniform(-math.pi, math.pi)))
        t = time.process_time()
        ik_attempt(world, target, NOMINAL_CONF)
        times.append(time.process_time() - t)
    assert float(np.median(times)) < 2e-3
