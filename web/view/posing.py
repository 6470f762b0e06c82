"""Posing a shown problem by dragging its objects in the 3D view.

Each object the domain places (the keys of ``DomainPlugin.supports``: what each object rests
on; tables and the robot are not among them) gets a viser transform control that moves it in
x and y and turns it about z.  While it is dragged its body follows the control, turned about
z only (roll and pitch are dropped).  On release the domain stands the object on the support
under the point it was dropped (``DomainPlugin.place_at``: the height from that table or
block, the yaw kept); the edited document is checked as the REST API checks one
(``load_document``: the envelope, then the domain's ``check``) and handed to ``save``, which
stores it (``queries.edit_problem``, as ``PUT /problems/{id}`` does: in place while no run was
made on the problem, else as a new problem).  A refused drop (nothing under it, an overlap, a
document the domain does not accept, a store that would not save) says why in the view's panel
and springs the object back to its last accepted pose.

Each accepted drag is appended to an ``EditLog`` (the problem edited, the problem now holding
the edit); the workbench page polls it (``GET /workbench/edits``) and reloads the problem in
its editor, so the page's editor and the view edit one document.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from lazytamp.domains.registry import CheckedDocument, DomainPlugin, load_document
from lazytamp.web.view.scene import SceneHandles

if TYPE_CHECKING:
    import viser

# Stores an edited (checked) document of problem ``problem_id``; the id of the problem that
# holds it (another one when the problem keeps the document its runs were made on).
Saver = Callable[[int, dict[str, Any]], int]

CONTROL_SCALE = 0.15  # m: the length of a control's arrows
EDITS_KEPT = 1000  # most edits an ``EditLog`` remembers


def yaw_of(wxyz: Sequence[float]) -> float:
    """The turn about z of viser's ``(w, x, y, z)`` quaternion (roll and pitch dropped)."""
    w, x, y, z = (float(v) for v in wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_wxyz(yaw: float) -> tuple[float, float, float, float]:
    """A turn of ``yaw`` about z as viser's ``(w, x, y, z)``."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


@dataclass(frozen=True)
class Edit:
    """One accepted drag: ``problem`` was edited; ``saved`` holds the edit (``problem`` itself,
    or a new problem when ``problem`` has runs)."""

    seq: int
    problem: int
    saved: int
    at: float


@dataclass
class EditLog:
    """The accepted drags of every tab, numbered from 1, the latest ``EDITS_KEPT`` kept."""

    edits: list[Edit] = field(default_factory=list)
    seq: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def add(self, problem: int, saved: int) -> Edit:
        with self.lock:
            self.seq += 1
            edit = Edit(self.seq, problem, saved, time.time())
            self.edits = [*self.edits[-(EDITS_KEPT - 1) :], edit]
            return edit

    def since(self, seq: int) -> list[Edit]:
        """The edits numbered above ``seq``, oldest first."""
        return self.read(seq)[0]

    def read(self, seq: int) -> tuple[list[Edit], int]:
        """The edits numbered above ``seq`` and the number of the latest, read together."""
        with self.lock:
            return [e for e in self.edits if e.seq > seq], self.seq


@dataclass
class Pose:
    position: tuple[float, float, float]
    wxyz: tuple[float, float, float, float]


class Posing:
    """The transform controls of one tab's problem and what a drag of each does.

    ``say`` writes the tab's panel line; ``on_saved(problem, saved)`` is told of each stored
    edit (outside ``lock``, the tab's lock, which every handler holds while it changes the
    scene)."""

    def __init__(
        self,
        target: viser.ClientHandle | viser.ViserServer,
        handles: SceneHandles,
        problem_id: int,
        checked: CheckedDocument[Any],
        plugin: DomainPlugin[Any],
        save: Saver,
        say: Callable[[str], None],
        lock: threading.Lock,
        on_saved: Callable[[int, int], None] | None = None,
    ) -> None:
        self.target, self.handles, self.plugin = target, handles, plugin
        self.problem_id, self.checked = problem_id, checked
        self.save, self.say, self.lock, self.on_saved = save, say, lock, on_saved
        self.controls: dict[str, Any] = {}
        self.poses: dict[str, Pose] = {}
        self.dragging: set[str] = set()  # between a drag's start and its end
        self.drawing = plugin.draw(checked)
        self.removed = False
        for name in movable(plugin, checked):
            node = handles.nodes.get(name)
            if node is None:
                continue
            pose = Pose(_vec(node.position), _quat(node.wxyz))
            control = target.scene.add_transform_controls(
                f"{handles.root}/posing/{name}",
                scale=CONTROL_SCALE,
                active_axes=(True, True, False),  # x, y arrows, the x-y plane, the turn about z
                depth_test=False,
                position=pose.position,
                wxyz=pose.wxyz,
            )
            control.on_update(self.on_event)
            self.controls[name], self.poses[name] = control, pose

    def remove(self) -> None:
        """Take the controls out of the scene; later events are ignored."""
        self.removed = True
        for control in self.controls.values():
            control.remove()
        self.controls.clear()

    def name_of(self, control: Any) -> str | None:
        return next((n for n, c in self.controls.items() if c is control), None)

    def on_event(self, event: Any) -> None:
        """A control's handler (``on_update``): an ``update`` during a drag moves the body
        along, the ``end`` of the drag stands it on its support or springs it back.  viser
        runs handlers on a thread pool, maybe out of order: an update that comes after its
        drag's end is dropped."""
        saved: tuple[int, int] | None = None
        with self.lock:
            name = None if self.removed else self.name_of(event.target)
            if name is None:
                return
            position, wxyz = _vec(event.target.position), _quat(event.target.wxyz)
            if event.phase == "start":
                self.dragging.add(name)
            elif event.phase == "update" and name in self.dragging:
                self.handles.set_pose(name, position, _xyzw(yaw_wxyz(yaw_of(wxyz))))
            elif event.phase == "end":
                self.dragging.discard(name)
                saved = self.drop(name, position, wxyz)
        if saved is not None and self.on_saved is not None:
            self.on_saved(*saved)

    def drop(
        self, name: str, position: Sequence[float], wxyz: Sequence[float]
    ) -> tuple[int, int] | None:
        """Stand ``name`` where it was dropped (the caller holds ``lock``): ``(problem, saved)``
        when the edit was stored, None (with a note, the object back at its last pose) when
        it was refused."""
        x, y, yaw = float(position[0]), float(position[1]), yaw_of(wxyz)
        document = self.checked.document.model_dump(mode="json")
        try:
            scene = self.plugin.place_at(document["scene"], name, x, y, yaw)
            checked, _ = load_document({**document, "scene": scene})
            edited = checked.document.model_dump(mode="json")
        except ValueError as exc:  # pydantic's errors are ValueErrors
            self.spring_back(name, f"{name} cannot stand there: {exc}")
            return None
        try:
            saved = self.save(self.problem_id, edited)
        except Exception as exc:  # the store refused: the scene stays as stored
            self.spring_back(name, f"{name} not moved: the edit was not saved ({exc})")
            return None
        edited_id, self.problem_id, self.checked = self.problem_id, saved, checked
        self.drawing = self.plugin.draw(checked)
        self.handles.follow(self.drawing)
        for other, control in self.controls.items():
            node = self.handles.nodes[other]
            pose = self.poses[other] = Pose(_vec(node.position), _quat(node.wxyz))
            control.position, control.wxyz = pose.position, pose.wxyz
        support = self.plugin.supports(scene).get(name)
        where = f" onto {support}" if support else ""
        copied = f" as new problem {saved} (problem {edited_id} has runs)"
        self.say(f"Moved {name}{where}; saved{copied if saved != edited_id else ''}.")
        return edited_id, saved

    def spring_back(self, name: str, why: str) -> None:
        """Put ``name`` and its control back at its last accepted pose and say ``why``."""
        pose = self.poses[name]
        self.handles.set_pose(name, pose.position, _xyzw(pose.wxyz))
        control = self.controls[name]
        control.position, control.wxyz = pose.position, pose.wxyz
        self.say(why)


def movable(plugin: DomainPlugin[Any], checked: CheckedDocument[Any]) -> list[str]:
    """The objects a drag may move: those the domain places (``supports``' keys) when it can
    stand one at a point (``place_at``); none otherwise."""
    if type(plugin).place_at is DomainPlugin.place_at:
        return []
    try:
        return list(plugin.supports(checked.document.scene))
    except ValueError:
        return []


def _vec(v: Sequence[float]) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _quat(q: Sequence[float]) -> tuple[float, float, float, float]:
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _xyzw(wxyz: Sequence[float]) -> tuple[float, float, float, float]:
    w, x, y, z = _quat(wxyz)
    return (x, y, z, w)
