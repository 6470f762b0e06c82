"""The scene builder puts every body of a domain's drawing at its document pose (read back from
viser's scene handles), sets the robot's joints, labels every body and outlines the goal."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lazytamp.domains.registry import get_domain, load_document

viser = pytest.importorskip("viser")

from lazytamp.web.view.scene import build_scene, to_xyzw  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


@pytest.fixture(scope="module")
def server():
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


@pytest.fixture(scope="module")
def clutter():
    plugin = get_domain("rearrangement")
    doc = plugin.generate("clutter", "test", 1, seed=3)[0]
    return plugin.draw(plugin.check(doc))


def same_rotation(a, b) -> bool:
    """Two unit quaternions for one rotation (q and -q are the same)."""
    return abs(abs(float(np.dot(a, b))) - 1.0) < 1e-6


def test_every_body_at_its_document_pose(server, clutter):
    handles = build_scene(server, clutter, root="/t1")
    try:
        assert set(handles.nodes) == {b.name for b in clutter.bodies}
        for body in clutter.bodies:
            node = handles.nodes[body.name]
            assert np.allclose(node.position, body.position, atol=1e-9), body.name
            assert same_rotation(to_xyzw(node.wxyz), body.orientation), body.name
            if body.shape == "box":
                assert np.allclose(node.dimensions, body.size), body.name
                assert np.allclose(np.array(node.color) / 255, body.color, atol=1 / 255)
        kinds = {b.kind for b in clutter.bodies}
        assert {"robot", "table", "block", "blocker"} <= kinds
        assert sum(b.kind == "table" for b in clutter.bodies) == 4
    finally:
        handles.remove()


def test_labels_and_goal_outlines(server, clutter):
    handles = build_scene(server, clutter, root="/t2")
    try:
        for body in clutter.bodies:
            assert handles.labels[body.name].text == body.label
        assert len(handles.goals) == len(clutter.goals) > 0
        sizes = {b.name: b.size for b in clutter.bodies}
        for outline, marker, label in zip(
            handles.goals, clutter.goals, handles.goal_labels, strict=True
        ):
            assert outline.wireframe and outline.opacity < 1
            assert np.allclose(outline.dimensions, sizes[marker.body])
            x, y, z = marker.position
            assert np.allclose(outline.position, (x, y, z + sizes[marker.body][2] / 2))
            assert label.text == marker.label
    finally:
        handles.remove()


def joint_frame(robot, name: str):
    for joint, frame in zip(robot._joint_map_values, robot._joint_frames, strict=True):
        if joint.name == name:
            return frame
    raise KeyError(name)


def test_robot_joints_set(server, clutter):
    panda = next(b for b in clutter.bodies if b.shape == "urdf")
    assert len(panda.joints) == 7
    handles = build_scene(server, clutter, root="/t3")
    try:
        robot = handles.robots[panda.name]
        # joint 1 turns about z from an identity origin: its frame is that rotation alone
        q1 = panda.joints[0]
        expected = (math.cos(q1 / 2), 0.0, 0.0, math.sin(q1 / 2))
        assert same_rotation(joint_frame(robot, "panda_joint1").wxyz, expected)
        handles.set_robot_joints(panda.name, [0.7, *panda.joints[1:]])
        moved = (math.cos(0.35), 0.0, 0.0, math.sin(0.35))
        assert same_rotation(joint_frame(robot, "panda_joint1").wxyz, moved)
        handles.set_pose("b1", (0.1, 0.2, 0.3), (0.0, 0.0, math.sin(0.5), math.cos(0.5)))
        assert np.allclose(handles.nodes["b1"].position, (0.1, 0.2, 0.3))
        assert same_rotation(handles.nodes["b1"].wxyz, (math.cos(0.5), 0, 0, math.sin(0.5)))
    finally:
        handles.remove()


def test_a_flat_domain_draws_as_boxes(server):
    data = json.loads((EXAMPLES / "pickplace2d.json").read_text())
    checked, plugin = load_document(data)
    drawing = plugin.draw(checked)
    handles = build_scene(server, drawing, root="/t4")
    try:
        assert all(b.shape == "box" for b in drawing.bodies)
        assert set(handles.nodes) == {b.name for b in drawing.bodies}
        for body in drawing.bodies:
            assert np.allclose(handles.nodes[body.name].position, body.position)
        assert not handles.robots
    finally:
        handles.remove()
