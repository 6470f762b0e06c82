"""Scene: the Panda with self-collision, four tables, blocks (domains/rearrangement/scene.py)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from lazytamp.domains.rearrangement.collision import CollisionChecker
from lazytamp.domains.rearrangement.scene import (
    NOMINAL_CONF,
    START_CONF,
    TABLE_TOP_Z,
    Pose,
    World,
)


@pytest.fixture(scope="module")
def world() -> World:
    return World({"blocks": [{"name": "b1", "kind": "block", "pose": [0.6, 0.0, 0.3475, 0.4]}]})


def test_four_tables_at_reference_places(world: World) -> None:
    assert set(world.tables) == {"red", "blue", "green", "purple"}
    lo, hi = world.aabb(world.tables["green"])
    # green is turned 90 degrees: 0.75 m along x, 0.40 m along y, top at 0.325
    assert hi[0] - lo[0] == pytest.approx(0.75, abs=1e-3)
    assert hi[1] - lo[1] == pytest.approx(0.40, abs=1e-3)
    assert hi[2] == pytest.approx(TABLE_TOP_Z, abs=1e-3)


def test_self_collision_set_up(world: World) -> None:
    cc = CollisionChecker(world)
    assert not cc.fixed_collision(START_CONF)  # link 6 / hand filtered: home is free
    # the elbow folded onto the shoulder: a self-collision only
    folded = (0.0, 0.0, 0.0, -3.0, 0.0, 0.3, 0.0)
    world.set_conf(folded)
    pb.performCollisionDetection(physicsClientId=world.client)
    pairs = {
        (c[1], c[2]) for c in pb.getContactPoints(bodyA=world.robot, physicsClientId=world.client)
    }
    assert pairs and all(a == b == world.robot for a, b in pairs)
    assert cc.fixed_collision(folded)


def test_nominal_posture_is_inside_the_red_table(world: World) -> None:
    assert CollisionChecker(world).fixed_collision(NOMINAL_CONF)


def test_block_poses_and_attach(world: World) -> None:
    p = Pose.from_xyz_yaw(0.5, 0.1, 0.3475, 1.0)
    world.set_pose("b1", p)
    got = world.get_pose("b1")
    assert got.distance(p)[0] < 1e-6 and got.distance(p)[1] < 1e-5
    assert got.yaw == pytest.approx(1.0, abs=1e-6)
    world.attach("b1")
    assert world.held == "b1"
    world.detach()
    assert world.held is None


def test_pose_algebra() -> None:
    a = Pose.from_xyz_yaw(0.1, 0.2, 0.3, 0.7)
    b = Pose.from_xyz_yaw(-0.4, 0.0, 0.1, -2.0)
    ident = a.multiply(a.inverse())
    assert np.allclose(ident.pos, 0, atol=1e-6)
    assert ident.distance(Pose((0, 0, 0)))[1] < 1e-3
    assert a.multiply(b).yaw == pytest.approx(math.remainder(0.7 - 2.0, 2 * math.pi), abs=1e-5)
