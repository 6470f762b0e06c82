"""A problem's scene in viser, from its domain's plain-data ``Drawing`` (domains/hooks.py).

Every body becomes a scene node under ``root``: a box (its full extents, pose, colour), a mesh
file (trimesh) or a URDF (yourdfpy with its meshes, drawn by ``viser.extras.ViserUrdf``, its
joints set to the drawing's configuration); each body with a label gets a text label above it;
each goal marker is a faint wireframe outline of the body it names, standing where the goal
wants that body (on top of its target).  ``target`` is a ``viser.ViserServer`` (every client
sees the scene) or a ``viser.ClientHandle`` (one browser tab sees it).

Drawing quaternions are ``(x, y, z, w)``; viser's are ``(w, x, y, z)``.
"""

from __future__ import annotations

import functools
import os
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from lazytamp.domains.hooks import Body, Drawing, GoalMarker, Quat, Vec3
from lazytamp.web.view.models import cached_meshes

if TYPE_CHECKING:
    import viser
    from viser.extras import ViserUrdf

GOAL_OPACITY = 0.35
LABEL_LIFT = 0.03  # m above a body's top face
MARKER_SIZE: Vec3 = (0.05, 0.05, 0.05)  # a goal outline for a body the drawing lacks
ROBOT_LABEL_HEIGHT = 1.0  # m above a URDF body's base (a label must clear the arm)


def to_wxyz(q: Quat) -> tuple[float, float, float, float]:
    """A drawing's ``(x, y, z, w)`` quaternion as viser's ``(w, x, y, z)``."""
    x, y, z, w = q
    return (w, x, y, z)


def to_xyzw(wxyz: Sequence[float]) -> Quat:
    """viser's ``(w, x, y, z)`` as a drawing's ``(x, y, z, w)``."""
    w, x, y, z = (float(v) for v in wxyz)
    return (x, y, z, w)


@dataclass
class SceneHandles:
    """The viser nodes of one drawn scene: ``nodes`` maps a body's name to its node (a box,
    mesh or, for a URDF, the frame the robot hangs from), ``labels`` a body's name to its
    label, ``robots`` a URDF body's name to its ``ViserUrdf``, ``goals`` each goal marker's
    outline in the drawing's order, ``goal_labels`` the labels of those that have one."""

    root: str
    nodes: dict[str, Any] = field(default_factory=dict)
    labels: dict[str, Any] = field(default_factory=dict)
    robots: dict[str, ViserUrdf] = field(default_factory=dict)
    goals: list[Any] = field(default_factory=list)
    goal_labels: list[Any] = field(default_factory=list)

    def set_pose(self, name: str, position: Vec3, orientation: Quat) -> None:
        """Move body ``name`` (KeyError when the scene has none); ``orientation`` is x,y,z,w."""
        node = self.nodes[name]
        node.position = tuple(float(v) for v in position)
        node.wxyz = to_wxyz(orientation)

    def set_robot_joints(self, name: str, joints: Sequence[float]) -> None:
        """Set URDF body ``name``'s joints; missing trailing joints (a gripper) keep their
        upper limit, extra values are dropped."""
        robot = self.robots[name]
        with _URDF_LOCK:
            robot.update_cfg(full_configuration(robot, joints))

    def follow(self, drawing: Drawing) -> None:
        """Move the drawn bodies and goal outlines to where ``drawing`` (the same problem with
        its objects moved) has them; a body this scene lacks is skipped."""
        for body in drawing.bodies:
            if body.name in self.nodes and body.name not in self.robots:
                self.set_pose(body.name, body.position, body.orientation)
        sizes = {b.name: b.size for b in drawing.bodies if b.shape == "box"}
        for handle, marker in zip(self.goals, drawing.goals, strict=False):
            handle.position = goal_position(marker, sizes)

    def remove(self) -> None:
        """Take every node of this scene out of the viser scene (a node's children, its label
        and a robot's links, go with it)."""
        for handle in [*self.goals, *self.nodes.values()]:
            handle.remove()
        for table in (self.nodes, self.labels, self.robots):
            table.clear()
        self.goals.clear()
        self.goal_labels.clear()


def full_configuration(robot: ViserUrdf, joints: Sequence[float]) -> np.ndarray:
    """``joints`` as a value for every actuated joint of ``robot``, in its order: the given
    ones first, the rest at their upper limit (0 when a joint has none)."""
    limits = list(robot.get_actuated_joint_limits().values())
    cfg = np.zeros(len(limits))
    for i, (_, upper) in enumerate(limits):
        cfg[i] = float(joints[i]) if i < len(joints) else float(upper or 0.0)
    return cfg


_URDF_LOCK = threading.Lock()  # a cached URDF is shared by every scene that draws it


_LOAD_LOCK = threading.Lock()  # one load of a model at a time (a preload and a tab wait in turn)


def load_urdf(path: str) -> Any:
    """A URDF with its meshes (yourdfpy), loaded once per path (meshes take seconds; the view
    server loads its domains' models ahead: ``lazytamp.web.view.models``); ``package://`` mesh
    paths resolve against the URDF's own folder, as ROS packages would.  Its kinematic state is
    shared: change it only under ``_URDF_LOCK``."""
    with _LOAD_LOCK:
        return _load_urdf(path)


@functools.lru_cache(maxsize=8)
def _load_urdf(path: str) -> Any:
    import yourdfpy  # type: ignore[import-untyped]  # the package ships no type information

    folder = os.path.dirname(os.path.abspath(path))

    def resolve(fname: str) -> str:
        if fname.startswith("package://"):
            rel = fname[len("package://") :]
            direct = os.path.join(folder, rel)
            if os.path.exists(direct):
                return direct
            return os.path.join(folder, rel.split("/", 1)[-1])
        return fname if os.path.isabs(fname) else os.path.join(folder, fname)

    return yourdfpy.URDF.load(
        path, build_scene_graph=True, load_meshes=True, filename_handler=resolve
    )


def build_scene(
    target: viser.ViserServer | viser.ClientHandle, drawing: Drawing, *, root: str = "/scene"
) -> SceneHandles:
    """Draw ``drawing`` into ``target``'s scene under ``root`` (a previous scene there is
    drawn over; remove the old handles first); the handles of what was drawn."""
    handles = SceneHandles(root)
    for body in drawing.bodies:
        _add_body(target, handles, body)
    sizes = {b.name: b.size for b in drawing.bodies if b.shape == "box"}
    for i, marker in enumerate(drawing.goals):
        handles.goals.append(_add_goal(target, f"{root}/goals/{i}", marker, sizes))
        if marker.label:
            lift = sizes.get(marker.body, MARKER_SIZE)[2] / 2 + LABEL_LIFT
            label = target.scene.add_label(
                f"{root}/goals/{i}/label", marker.label, position=(0.0, 0.0, lift)
            )
            handles.goal_labels.append(label)
    return handles


def _add_body(
    target: viser.ViserServer | viser.ClientHandle, handles: SceneHandles, body: Body
) -> None:
    scene = target.scene
    path = f"{handles.root}/bodies/{body.name}"
    position, wxyz = body.position, to_wxyz(body.orientation)
    top = body.size[2] / 2
    node: Any
    if body.shape == "box":
        node = scene.add_box(
            path, color=body.color, dimensions=body.size, position=position, wxyz=wxyz
        )
    elif body.shape == "mesh":
        import trimesh

        assert body.path is not None, f"mesh body {body.name!r} has no path"
        mesh = cast("trimesh.Trimesh", trimesh.load(body.path, force="mesh"))
        node = scene.add_mesh_trimesh(path, mesh, scale=body.size, position=position, wxyz=wxyz)
    else:
        from viser.extras import ViserUrdf

        assert body.path is not None, f"URDF body {body.name!r} has no path"
        node = scene.add_frame(path, show_axes=False, position=position, wxyz=wxyz)
        urdf = load_urdf(body.path)  # once per path (_LOAD_LOCK: tabs opened at once wait)
        with _URDF_LOCK:
            robot = ViserUrdf(
                cached_meshes(target, body.path, path), urdf_or_path=urdf, root_node_name=path
            )
            robot.update_cfg(full_configuration(robot, body.joints))
        handles.robots[body.name] = robot
        top = ROBOT_LABEL_HEIGHT
    handles.nodes[body.name] = node
    if body.label:
        handles.labels[body.name] = scene.add_label(
            f"{path}/label", body.label, position=(0.0, 0.0, top + LABEL_LIFT)
        )


def _add_goal(
    target: viser.ViserServer | viser.ClientHandle,
    path: str,
    marker: GoalMarker,
    sizes: dict[str, Vec3],
) -> Any:
    """A faint outline of ``marker.body`` standing on ``marker.position`` (a top face)."""
    return target.scene.add_box(
        path,
        color=marker.color,
        dimensions=sizes.get(marker.body, MARKER_SIZE),
        wireframe=True,
        opacity=GOAL_OPACITY,
        position=goal_position(marker, sizes),
        cast_shadow=False,
        receive_shadow=False,
    )


def goal_position(marker: GoalMarker, sizes: dict[str, Vec3]) -> Vec3:
    """The centre of a goal outline: the body's box standing on ``marker.position``."""
    size = sizes.get(marker.body, MARKER_SIZE)
    x, y, z = marker.position
    return (x, y, z + size[2] / 2)
