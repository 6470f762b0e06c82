"""What the rearrangement domain's events mean in the 3-D view: the plugin's
``bodies_of_stream``, ``ghosts_of_stream`` and ``moved_by_action`` hooks, and the generic
defaults of ``DomainPlugin`` for a domain that offers none."""

from __future__ import annotations

import math

import pytest

from lazytamp.domains.rearrangement.kinematics import fk
from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.domains.rearrangement.scene import Pose, World
from lazytamp.domains.rearrangement.view_events import parse_pose
from lazytamp.domains.registry import get_domain
from lazytamp.domains.view import GhostConf, GhostPath, GhostPose, Move
from lazytamp.planner.events import to_jsonable

Q0 = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
Q1 = [0.3, -0.5, 0.1, -2.0, 0.0, 1.6, 0.5]


@pytest.fixture(scope="module")
def checked():  # noqa: ANN201
    doc = PLUGIN.generate("clutter", "train", 1, 0)[0]
    return PLUGIN.check(doc)


@pytest.fixture(scope="module")
def world() -> World:
    return World()


def test_moved_by_action_names_the_block_and_its_support(checked) -> None:  # noqa: ANN001
    b = checked.scene.blocks[0].name
    other = checked.scene.blocks[1].name
    assert PLUGIN.moved_by_action(checked, f"(pick {b} p_{b} red #o0 q_init #o1 #o2 #o3)") == Move(
        b, None
    )
    assert PLUGIN.moved_by_action(checked, f"(place {b} #o4 blue #o0 #o1 #o5 #o6 #o7)") == Move(
        b, "blue"
    )
    stack = f"(stack {b} #o4 {other} p_{other} #o0 #o1 #o5 #o6 #o7)"
    assert PLUGIN.moved_by_action(checked, stack) == Move(b, other)
    assert PLUGIN.moved_by_action(checked, "(wave nobody)") is None
    assert PLUGIN.moved_by_action(checked, "(pick nosuchblock p red)") is None


def test_bodies_of_stream_are_the_scene_objects_among_the_inputs(checked) -> None:  # noqa: ANN001
    b, x = checked.scene.blocks[0].name, checked.scene.blocks[1].name
    inputs = [b, "Pose(pos=(0, 0, 0), quat=(0, 0, 0, 1))", {"pose": [0] * 7, "k": 1}, Q0, Q1, x]
    assert PLUGIN.bodies_of_stream(checked, "test-cfree-kin", inputs) == (b, x)
    assert PLUGIN.bodies_of_stream(checked, "sample-table-place", [b, "red"]) == (b, "red")


@pytest.mark.parametrize("as_repr", [True, False])
def test_a_sampled_placement_is_a_ghost_of_its_block(checked, as_repr: bool) -> None:  # noqa: ANN001
    b = checked.scene.blocks[0].name
    pose = Pose.from_xyz_yaw(0.55, 0.1, 0.35, 0.7)
    value = to_jsonable(pose) if as_repr else pose.to_list()
    (ghost,) = PLUGIN.ghosts_of_stream(checked, "sample-table-place", [b, "red"], [value])
    assert isinstance(ghost, GhostPose) and ghost.body == b
    assert ghost.position == pytest.approx(pose.pos)
    assert ghost.orientation == pytest.approx(pose.quat)


def test_an_ik_solution_is_a_ghost_arm_whose_hand_is_forward_kinematics(
    checked,
    world: World,  # noqa: ANN001
) -> None:
    b = checked.scene.blocks[0].name
    (ghost,) = PLUGIN.ghosts_of_stream(checked, "inverse-kinematics", [b, "p", "g"], [Q0, Q1])
    assert isinstance(ghost, GhostConf) and ghost.robot == "panda"
    assert ghost.joints == pytest.approx(Q1)
    hand = fk(world, Q1)
    assert ghost.hand[0] == pytest.approx(hand.pos, abs=1e-6)
    assert ghost.links[0] == (0.0, 0.0, 0.0) and ghost.links[-1] == pytest.approx(hand.pos)


def test_a_planned_motion_is_the_end_effector_path(checked, world: World) -> None:  # noqa: ANN001
    segments = [
        {"kind": "transit", "holding": None, "gripper": "open", "path": [Q0, Q1]},
        {"kind": "approach", "holding": None, "gripper": "open", "path": [Q1, Q0]},
    ]
    b = checked.scene.blocks[0].name
    (ghost,) = PLUGIN.ghosts_of_stream(
        checked, "plan-pick-motion", [Q0, b, "p", "g", Q0, Q1], [segments]
    )
    assert isinstance(ghost, GhostPath)
    steps = math.ceil(max(abs(a - c) for a, c in zip(Q0, Q1, strict=True)) / 0.15)
    assert len(ghost.points) == 2 * steps + 1
    assert ghost.points[0] == pytest.approx(fk(world, Q0).pos, abs=1e-6)
    assert ghost.points[steps] == pytest.approx(fk(world, Q1).pos, abs=1e-6)


def test_values_that_are_no_ghost_draw_nothing(checked) -> None:  # noqa: ANN001
    b = checked.scene.blocks[0].name
    assert PLUGIN.ghosts_of_stream(checked, "sample-grasp", [b], [{"pose": [0] * 7, "k": 0}]) == ()
    assert PLUGIN.ghosts_of_stream(checked, "sample-table-place", [b, "red"], ["junk"]) == ()
    assert PLUGIN.ghosts_of_stream(checked, "test-cfree-pose", [b, "p", "x", "q"], []) == ()
    assert parse_pose("Pose(pos=(1, 2), quat=())") is None


def test_generic_defaults_for_a_domain_without_view_hooks() -> None:
    plugin = get_domain("pickplace2d")
    doc = plugin.generate(plugin.families[0], "train", 1, 0)[0] if plugin.families else None
    if doc is None:
        pytest.skip("pickplace2d generates no problems")
    checked = plugin.check(doc)
    assert plugin.bodies_of_stream(checked, "s", ["a", 1.0, [0, 1], "b"]) == ("a", "b")
    assert plugin.ghosts_of_stream(checked, "s", ["a"], [[1.0, 2.0]]) == ()
    assert plugin.moved_by_action(checked, "(pick a b)") is None
