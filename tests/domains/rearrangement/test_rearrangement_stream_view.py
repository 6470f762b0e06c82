"""``stream_view``: what a stream evaluation of the planner's events (JSON, as the events carry
it) is in the 3-D view: the bodies it involves, a placement's pose, IK confs, a motion's path."""

from __future__ import annotations

import numpy as np

from lazytamp.domains.rearrangement.scene import Pose
from lazytamp.domains.rearrangement.streams import Conf, Segment, Trajectory
from lazytamp.domains.registry import get_domain
from lazytamp.planner.events import to_jsonable


def checked():
    plugin = get_domain("rearrangement")
    return plugin, plugin.check(plugin.generate("clutter", "test", 1, seed=1)[0])


def test_a_placement_is_a_pose_of_its_block():
    plugin, doc = checked()
    pose = Pose.from_xyz_yaw(0.6, 0.1, 0.35, 0.3)
    view = plugin.stream_view(doc, "sample-table-place", ["b1", "red"], to_jsonable([pose]))
    assert view.bodies == ("b1", "red")
    (value,) = view.values
    assert value.kind == "pose" and value.body == "b1"
    assert np.allclose(value.position, pose.pos) and np.allclose(value.orientation, pose.quat)


def test_ik_gives_confs_and_a_motion_a_path():
    plugin, doc = checked()
    pre, q = Conf(tuple([0.1] * 7)), Conf(tuple([0.2] * 7))
    view = plugin.stream_view(doc, "inverse-kinematics", ["b1", [0] * 7, {}], to_jsonable([pre, q]))
    assert [v.kind for v in view.values] == ["conf", "conf"]
    assert view.values[1].joints == q.q and view.values[0].body == "panda"
    path = [np.zeros(7), np.full(7, 0.5)]
    traj = Trajectory([Segment("transit", None, "open", path)])
    view = plugin.stream_view(doc, "plan-pick-motion", [[0] * 7, "b2"], to_jsonable([traj]))
    (value,) = view.values
    assert value.kind == "path" and len(value.path) == 2 and value.path[1][0] == 0.5
    assert view.bodies == ("b2",)


def test_a_failed_collision_test_names_the_obstacle():
    plugin, doc = checked()
    view = plugin.stream_view(doc, "test-cfree-traj", [[], "x1", [0.0] * 7], None)
    assert view.bodies == ("x1",) and view.values == ()


def test_the_default_names_the_scene_objects_only():
    plugin = get_domain("pickplace2d")
    doc = plugin.check(plugin.generate("growing", "test", 1, 0)[0])
    name = plugin.draw(doc).bodies[0].name
    view = plugin.stream_view(doc, "any", [name, "not-an-object", 3], [1.0])
    assert view.bodies == ((name,) if name in str(doc.document.scene) else ())
    assert view.values == ()
