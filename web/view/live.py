"""The live 3-D view of a LAZY run (paper, Algorithm 1 and its "Skeleton Refinement"), drawn
from the run's event rows (``lazytamp.planner.events.row_to_dict``: what the event stream
carries) into a viser scene and GUI under the prefix ``/live``.

What it draws: the latest skeleton candidate (its actions in the panel, the moves it makes as
arrows from each block to where the skeleton puts it); during refinement, the values sampled so
far where they live (the plugin's ``ghosts_of_stream``): a placement as a translucent ghost
block, an IK conf as a stick arm with its hand frame (and the newest conf on a translucent copy
of the robot where the server gives one: ``GhostArm``), a motion as the end effector's path;
each failed refinement in red at the failing action (where it was to put its block), with the
failing stream and the objects it involved (``bodies_of_stream``: the blocker a grasp or path
collides with) highlighted; a tally of failures per CG key (the counts of Φ, from
``feasibility_updated``); counters (expansions, skeletons, stream evaluations, elapsed).

A run can emit 10,000 events a second, so drawing is throttled: ``feed`` only records (an O(1)
update per row, under a lock), ``flush`` (called by a timer, ~20 Hz) draws the latest state:
one ghost per CG key (a re-sampled key supersedes its ghost), at most ``MAX_GHOSTS`` ghosts
(oldest dropped), the ghosts of a skeleton dropped when the next one's refinement starts, the
latest ``MAX_FAILURES_DRAWN`` failures in the scene; the panel says how many events were
superseded before they were drawn.  Drawing is kept cheap for viser and the browser: a ghost's
scene nodes are drawn over in place (only the changed arguments are set; the nodes of a slot
given up are hidden and reused by a later key), and the ghosts of one stream evaluation are
computed once for all tabs of equal documents (the tabs watching one run).  What events mean in 3-D comes from the domain plugin's hooks
only; viser is imported by the caller (the scene and GUI objects are passed in).

Use: ``view = LiveView(client.scene, client.gui, plugin.draw(checked), plugin, checked)``, then
``view.feed(rows)`` as rows arrive and ``view.flush()`` on a timer; ``view.remove()`` at the end.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from lazytamp.domains.hooks import RGB, Drawing, Quat, Vec3
from lazytamp.domains.registry import CheckedDocument, DomainPlugin
from lazytamp.domains.view import Ghost, GhostConf, GhostPath, GhostPose, Move

PREFIX = "/live"
MAX_GHOSTS = 24  # ghost values drawn at once (the most recent CG keys)
MAX_FAILURES_DRAWN = 3  # failed refinements drawn in the scene (the latest)
TALLY_ROWS = 8  # CG keys listed in the failure tally
GHOSTS_CACHED = 4096  # stream evaluations whose ghosts are kept for the other tabs
GHOST_OPACITY = 0.35
GHOST_ARM_INTERVAL = 0.25  # s: the ghost arm is re-posed at most this often per tab
RED = (230, 30, 30)
ARROW = (40, 90, 220)
ARM = (120, 120, 140)
PATH = (20, 160, 200)

Row = dict[str, Any]


def _rgb(c: RGB) -> tuple[int, int, int]:
    return (round(c[0] * 255), round(c[1] * 255), round(c[2] * 255))


def _wxyz(q: Quat) -> tuple[float, float, float, float]:
    """Drawing quaternions are (x, y, z, w); viser's are (w, x, y, z)."""
    return (q[3], q[0], q[1], q[2])


class GhostArm(Protocol):
    """A translucent copy of a robot (the server's: it loads the robot's model once) that
    shows the newest sampled conf; ``joints`` as a ``GhostConf`` has them (the arm's)."""

    def show(self, robot: str, joints: Sequence[float]) -> None: ...

    def hide(self) -> None: ...


@dataclass(frozen=True)
class Failure:
    """One failed refinement: the action it could not ground and the last stream evaluation
    that failed before it (None when none did), with the bodies it involved."""

    skeleton_id: int
    action_index: int
    action: str
    stream: str | None
    cg_key: str | None
    bodies: tuple[str, ...]


@dataclass
class Counters:
    events: int = 0
    expansions: int = 0
    skeletons: int = 0
    evaluations: int = 0
    failures: int = 0
    skipped: int = 0  # events superseded before a flush drew them
    first_t: float | None = None
    last_t: float | None = None
    solved: bool = False

    @property
    def elapsed(self) -> float:
        if self.first_t is None or self.last_t is None:
            return 0.0
        return self.last_t - self.first_t


@dataclass
class _Recorded:
    """What ``feed`` records between two flushes (guarded by ``LiveView._lock``)."""

    counters: Counters = field(default_factory=Counters)
    skeleton: Row | None = None
    skeleton_dirty: bool = False
    ghost_rows: dict[str, Row] = field(default_factory=dict)  # cg key -> latest successful row
    ghost_dirty: set[str] = field(default_factory=set)
    ghosts_reset: bool = False
    last_failed: Row | None = None  # the latest failed evaluation of the current refinement
    failures: list[tuple[Row, Row | None]] = field(default_factory=list)  # not yet drawn
    tally: dict[str, tuple[int, int]] = field(default_factory=dict)  # cg key -> attempts, successes
    tally_dirty: bool = False


class LiveView:
    """One client's live view of one run: ``feed`` event rows, ``flush`` to draw."""

    def __init__(
        self,
        scene_api: Any,
        gui_api: Any,
        drawing: Drawing,
        plugin: DomainPlugin[Any],
        checked: CheckedDocument[Any],
        *,
        prefix: str = PREFIX,
        ghost_arm: GhostArm | None = None,
    ) -> None:
        self.scene = scene_api
        self.ghost_arm = ghost_arm
        self.arm_conf: GhostConf | None = None  # the newest sampled conf, for ``ghost_arm``
        self._arm_posed: GhostConf | None = None  # the conf ``ghost_arm`` shows
        self._arm_posed_at = -math.inf  # when it was posed (time.monotonic)
        self.drawing = drawing
        self.plugin = plugin
        self.checked = checked
        self.prefix = prefix
        self._bodies = {b.name: b for b in drawing.bodies}
        self._doc_key = _document_key(checked)
        self._lock = threading.Lock()
        self._flush_lock = threading.Lock()
        self._rec = _Recorded()
        self.nodes: dict[str, Any] = {}  # scene node name -> viser handle (what is drawn now)
        self._made: dict[str, tuple[str, dict[str, Any]]] = {}  # name -> its make and arguments
        self.ghosts: dict[str, tuple[Ghost, ...]] = {}  # cg key -> its drawn ghosts
        self.failures: list[Failure] = []  # every failed refinement, in order
        self.skeleton: tuple[int, list[str]] | None = None  # the drawn skeleton
        self.moves: list[Move | None] = []  # what each of its actions moves
        self.landings: dict[int, Vec3] = {}  # action index -> where it puts its body's centre
        self.counters = Counters()  # as of the last flush
        self.drawn_t: float | None = None  # the newest event's time the last flush drew
        self._ghost_slots: dict[str, int] = {}
        self._next_slot = 0
        self._spare: dict[str, Any] = {}  # hidden nodes of unused slots, drawn over later
        self._spare_slots: set[int] = set()
        self._slot_layout: dict[int, tuple[tuple[str, str], ...]] = {}  # slot -> its nodes
        self._handlers: dict[str, Callable[[_Recorded, Row], None]] = {
            "node_expanded": _on_expanded,
            "skeleton_found": _on_skeleton,
            "refinement_started": _on_refinement,
            "stream_evaluated": _on_stream,
            "refinement_failed": _on_failed,
            "feasibility_updated": _on_feasibility,
            "solved": _on_solved,
        }
        self._panel = _Panel(gui_api)

    # ------------------------------------------------------------------ recording
    def feed(self, rows: Iterable[Row]) -> None:
        """Record event rows (cheap: no drawing, no domain hook)."""
        handlers = self._handlers
        with self._lock:
            rec = self._rec
            c = rec.counters
            for row in rows:
                c.events += 1
                t = row.get("t")
                if t is not None:
                    if c.first_t is None:
                        c.first_t = t
                    c.last_t = t
                handler = handlers.get(row.get("kind", ""))
                if handler is not None:
                    handler(rec, row)

    # ------------------------------------------------------------------ drawing
    def flush(self) -> None:
        """Draw the latest recorded state (safe to call from a timer thread)."""
        with self._flush_lock:
            with self._lock:
                rec = self._rec
                skeleton = rec.skeleton if rec.skeleton_dirty else None
                reset = rec.ghosts_reset
                dirty = {k: rec.ghost_rows[k] for k in rec.ghost_dirty if k in rec.ghost_rows}
                live_keys = set(rec.ghost_rows)
                failures = rec.failures
                tally = dict(rec.tally) if rec.tally_dirty else None
                rec.skeleton_dirty = rec.ghosts_reset = rec.tally_dirty = False
                rec.ghost_dirty = set()
                rec.failures = []
                c = rec.counters
                self.counters = Counters(**vars(c))
            if skeleton is not None:
                self._draw_skeleton(skeleton)
            self._draw_ghosts(reset, dirty, live_keys)
            self._pose_arm()
            for row, failed in failures:
                self._draw_failure(row, failed)
            self._panel.update(self.counters, self.skeleton, self.failures, tally)
            self.drawn_t = self.counters.last_t

    def ghost_nodes(self, cg_key: str) -> list[str]:
        """The scene nodes drawn for the ghosts of ``cg_key`` (none when it is not drawn)."""
        slot = self._ghost_slots.get(cg_key)
        if slot is None:
            return []
        base = f"{self.prefix}/ghosts/{slot}/"
        return sorted(n for n in self.nodes if n.startswith(base))

    def remove(self) -> None:
        """Remove everything this view drew (scene nodes and panel)."""
        with self._flush_lock:
            for name in [*self.nodes, *self._spare]:
                self._remove(name)
            self._panel.remove()

    # ------------------------------------------------------------------ scene nodes
    def _add(self, name: str, make: Callable[..., Any], **kwargs: Any) -> Any:
        self._remove(name)
        handle = make(name, **kwargs)
        self.nodes[name] = handle
        self._made[name] = (getattr(make, "__name__", ""), kwargs)
        return handle

    def _put(self, name: str, make: Callable[..., Any], **kwargs: Any) -> Any:
        """Like ``_add``, but a node ``name`` already drawn by the same ``make`` (or hidden as
        a spare) is changed in place: only the arguments that differ are set on it (far
        cheaper, for viser and for the browser, than a new node)."""
        spare = self._spare.pop(name, None)
        if spare is not None:
            self.nodes[name] = spare
            spare.visible = True
        handle = self.nodes.get(name)
        made = self._made.get(name)
        if handle is None or made is None or made[0] != getattr(make, "__name__", ""):
            return self._add(name, make, **kwargs)
        old = made[1]
        changed = {k: v for k, v in kwargs.items() if not _same(old.get(k), v)}
        if set(kwargs) != set(old):
            return self._add(name, make, **kwargs)
        for key, value in changed.items():
            setattr(handle, key, value)
        self._made[name] = (made[0], kwargs)
        return handle

    def _remove(self, name: str) -> None:
        handle = self.nodes.pop(name, None) or self._spare.pop(name, None)
        self._made.pop(name, None)
        if handle is not None:
            handle.remove()

    def _hide(self, name: str) -> None:
        """Hide a drawn node and keep it as a spare (``_put`` shows it again)."""
        handle = self.nodes.pop(name)
        handle.visible = False
        self._spare[name] = handle

    def _free_slot(self, freed: list[int], layout: tuple[tuple[str, str], ...]) -> int:
        """A ghost slot for a new key whose nodes are ``layout``: one given up in this flush
        or a spare one that has the same nodes (drawn over in place), else one given up in
        this flush, else a new one."""
        same = [s for s in freed if self._slot_layout.get(s) == layout]
        spare = sorted(s for s in self._spare_slots if self._slot_layout.get(s) == layout)
        if same or spare or freed:
            slot = same[-1] if same else spare[0] if spare else freed[-1]
            if slot in freed:
                freed.remove(slot)
            self._spare_slots.discard(slot)
            return slot
        self._next_slot += 1
        return self._next_slot - 1

    def _remove_under(self, prefix: str) -> None:
        for name in [n for n in self.nodes if n.startswith(prefix)]:
            self._remove(name)

    def _top(self, name: str) -> Vec3 | None:
        b = self._bodies.get(name)
        if b is None:
            return None
        return (b.position[0], b.position[1], b.position[2] + b.size[2] / 2)

    # ------------------------------------------------------------------ skeleton
    def _draw_skeleton(self, row: Row) -> None:
        base = f"{self.prefix}/skeleton"
        self._remove_under(base + "/")
        actions = [str(a) for a in row.get("actions", [])]
        self.skeleton = (int(row.get("skeleton_id", -1)), actions)
        self.moves = [self.plugin.moved_by_action(self.checked, a) for a in actions]
        self.landings = {}
        where = {n: b.position for n, b in self._bodies.items()}
        arrows: list[tuple[Vec3, Vec3]] = []
        for i, move in enumerate(self.moves):
            if move is None or move.target is None or move.body not in where:
                continue
            end = self._landing(move, where)
            if end is None:
                continue
            arrows.append((where[move.body], end))
            where[move.body] = end
            self.landings[i] = end
            self._add(f"{base}/label_{i}", self.scene.add_label, text=str(i + 1), position=end)
        if arrows:
            self._add(
                f"{base}/arrows",
                self.scene.add_arrows,
                points=np.array(arrows, dtype=np.float32),
                colors=ARROW,
                shaft_radius=0.006,
                head_radius=0.015,
                head_length=0.03,
            )

    def _landing(self, move: Move, where: dict[str, Vec3]) -> Vec3 | None:
        """Where ``move`` puts its body's centre: on top of the target (where it is now)."""
        assert move.target is not None
        target, body = self._bodies.get(move.target), self._bodies.get(move.body)
        if target is None or body is None or move.target not in where:
            return None
        tx, ty, tz = where[move.target]
        return (tx, ty, tz + target.size[2] / 2 + body.size[2] / 2)

    # ------------------------------------------------------------------ ghosts
    def _draw_ghosts(self, reset: bool, dirty: dict[str, Row], live: set[str]) -> None:
        """Draw the dirty keys' ghosts, each key in a slot (``ghosts/<slot>/``).  A slot given
        up (its key dropped, or a new refinement) is drawn over by the next new key; one left
        over at the end of the flush is hidden, kept for a later key (``_spare``), so that
        the scene mostly changes nodes in place instead of making new ones."""
        base = f"{self.prefix}/ghosts"
        freed: list[int] = []  # slots given up in this flush (their nodes still shown)
        if reset:
            freed += self._ghost_slots.values()
            self.ghosts.clear()
            self._ghost_slots.clear()
        for key in [k for k in self._ghost_slots if k not in live]:
            freed.append(self._ghost_slots.pop(key))
            self.ghosts.pop(key, None)
        freed.sort(reverse=True)
        for key, row in dirty.items():
            ghosts = self._ghosts_of(row)
            self.ghosts[key] = ghosts
            nodes = [n for j, g in enumerate(ghosts) for n in self._ghost_nodes(str(j), g)]
            layout = tuple((name, getattr(make, "__name__", "")) for name, make, _ in nodes)
            slot = self._ghost_slots.get(key)
            if slot is None:
                slot = self._ghost_slots[key] = self._free_slot(freed, layout)
            self._slot_layout[slot] = layout
            where = f"{base}/{slot}/"
            drawn = {where + name for name, _ in layout}
            for name in [n for n in [*self.nodes, *self._spare] if n.startswith(where)]:
                if name not in drawn:  # before drawing: a node takes its children along
                    self._remove(name)
            for name, make, kwargs in nodes:
                self._put(where + name, make, **kwargs)
        for slot in freed:
            for name in [n for n in self.nodes if n.startswith(f"{base}/{slot}/")]:
                self._hide(name)
            self._spare_slots.add(slot)
        self._show_arm(reset, dirty)

    def _show_arm(self, reset: bool, dirty: dict[str, Row]) -> None:
        """The newest sampled conf on ``ghost_arm`` (hidden when a refinement starts)."""
        if self.ghost_arm is None:
            return
        newest: tuple[float, GhostConf] | None = None
        for key, row in dirty.items():
            for ghost in self.ghosts.get(key, ()):
                t = float(row.get("t") or 0.0)
                if isinstance(ghost, GhostConf) and (newest is None or t >= newest[0]):
                    newest = (t, ghost)
        if newest is not None:
            self.arm_conf = newest[1]
        elif reset and self.arm_conf is not None:
            self.arm_conf = self._arm_posed = None
            self.ghost_arm.hide()

    def _pose_arm(self) -> None:
        """Pose ``ghost_arm`` at ``arm_conf`` when it shows another one and it was last posed
        ``GHOST_ARM_INTERVAL`` ago or more (each pose is a forward-kinematics pass and a
        transform per link; between poses the stick figure shows the newest conf)."""
        conf = self.arm_conf
        if self.ghost_arm is None or conf is None or conf is self._arm_posed:
            return
        now = time.monotonic()
        if now - self._arm_posed_at < GHOST_ARM_INTERVAL:
            return
        self.ghost_arm.show(conf.robot, conf.joints)
        self._arm_posed, self._arm_posed_at = conf, now

    def _ghosts_of(self, row: Row) -> tuple[Ghost, ...]:
        """The plugin's ghosts of a stream evaluation, shared by the views of equal documents
        (the tabs that watch one run: the hook's kinematics are computed once for all)."""
        stream, inputs, outputs = str(row.get("stream")), row.get("inputs", []), row["outputs"]
        key = (id(self.plugin), self._doc_key, stream, _key(inputs), _key(outputs))
        with _GHOSTS_LOCK:
            ghosts = _GHOSTS.get(key)
            if ghosts is not None:
                _GHOSTS.move_to_end(key)
                return ghosts
        ghosts = self.plugin.ghosts_of_stream(self.checked, stream, inputs, outputs)
        with _GHOSTS_LOCK:
            _GHOSTS[key] = ghosts
            while len(_GHOSTS) > GHOSTS_CACHED:
                _GHOSTS.popitem(last=False)
        return ghosts

    def _ghost_nodes(self, name: str, ghost: Ghost) -> list[tuple[str, Callable[..., Any], Row]]:
        """The scene nodes that draw one ghost at ``name`` (relative to its slot): (node,
        make, its arguments)."""
        if isinstance(ghost, GhostPose):
            body = self._bodies.get(ghost.body)
            if body is None:
                return []
            box = {
                "color": _rgb(body.color),
                "dimensions": body.size,
                "opacity": GHOST_OPACITY,
                "position": ghost.position,
                "wxyz": _wxyz(ghost.orientation),
                "cast_shadow": False,
            }
            return [(name, self.scene.add_box, box)]
        if isinstance(ghost, GhostConf):
            pos, quat = ghost.hand
            frame = {"axes_length": 0.06, "axes_radius": 0.004, "position": pos}
            out = [(name + "/hand", self.scene.add_frame, {**frame, "wxyz": _wxyz(quat)})]
            if len(ghost.links) >= 2:
                segs = _segments(ghost.links)
                out.append((name + "/arm", self.scene.add_line_segments, _lines(segs, ARM)))
            return out
        if isinstance(ghost, GhostPath) and len(ghost.points) >= 2:
            segs = _segments(ghost.points)
            return [(name + "/path", self.scene.add_line_segments, _lines(segs, PATH))]
        return []

    # ------------------------------------------------------------------ failures
    def _draw_failure(self, row: Row, failed: Row | None) -> None:
        index = int(row.get("action_index", -1))
        action = str(row.get("action", ""))
        move = self.plugin.moved_by_action(self.checked, action)
        stream = str(failed["stream"]) if failed is not None else None
        involved = (
            self.plugin.bodies_of_stream(self.checked, stream, failed.get("inputs", []))
            if failed is not None and stream is not None
            else ()
        )
        names = [move.body] if move is not None else []
        names += [n for n in involved if n not in names]
        bodies = tuple(n for n in names if n in self._bodies)
        failure = Failure(
            int(row.get("skeleton_id", -1)),
            index,
            action,
            stream,
            str(failed["cg_key"]) if failed is not None else None,
            bodies,
        )
        self.failures.append(failure)
        n = len(self.failures) - 1
        self._remove_under(f"{self.prefix}/failures/{n - MAX_FAILURES_DRAWN}/")
        base = f"{self.prefix}/failures/{n}"
        for name in bodies:
            b = self._bodies[name]
            self._add(
                f"{base}/{name}",
                self.scene.add_box,
                color=RED,
                dimensions=tuple(s * 1.15 + 0.004 for s in b.size),
                opacity=0.5,
                position=b.position,
                wxyz=_wxyz(b.orientation),
                cast_shadow=False,
            )
        landing = self.landings.get(index)
        drawn = self.skeleton is not None and self.skeleton[0] == failure.skeleton_id
        if move is not None and landing is not None and drawn and move.body in self._bodies:
            b = self._bodies[move.body]  # where the failing action was to put its body
            self._add(
                f"{base}/target",
                self.scene.add_box,
                color=RED,
                dimensions=b.size,
                opacity=0.3,
                position=landing,
                cast_shadow=False,
            )
        at = self._top(bodies[0]) if bodies else None
        if at is not None:
            text = f"failed: action {index + 1} {action}" + (f" ({stream})" if stream else "")
            self._add(f"{base}/label", self.scene.add_label, text=text, position=at)


_GHOSTS: OrderedDict[tuple[Any, ...], tuple[Ghost, ...]] = OrderedDict()  # _ghosts_of's
_GHOSTS_LOCK = threading.Lock()


def _key(value: Any) -> str:
    return json.dumps(value, separators=(",", ":"), default=repr)


def _document_key(checked: CheckedDocument[Any]) -> str:
    """The checked document's identity for the ghost cache (its JSON; a stand-in without a
    pydantic document is its own)."""
    document = getattr(checked, "document", None)
    dump = getattr(document, "model_dump_json", None)
    return f"id:{id(checked)}" if dump is None else str(dump())


def _segments(points: Sequence[Vec3]) -> np.ndarray:
    pts = np.array(points, dtype=np.float32)
    return np.stack([pts[:-1], pts[1:]], axis=1)


def _lines(segments: np.ndarray, color: tuple[int, int, int]) -> Row:
    """Line segments in one colour (one RGB for all: a node drawn over with another number of
    segments needs only its points set)."""
    return {"points": segments, "colors": color}


def _same(a: Any, b: Any) -> bool:
    """Whether two arguments of a scene node are equal (arrays and tuples by value)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.shape(a) == np.shape(b) and np.array_equal(a, b))
    return bool(a == b)


# ---------------------------------------------------------------------- event handlers
def _on_expanded(rec: _Recorded, row: Row) -> None:
    rec.counters.expansions += 1


def _on_skeleton(rec: _Recorded, row: Row) -> None:
    rec.counters.skeletons += 1
    if rec.skeleton_dirty:
        rec.counters.skipped += 1  # the previous skeleton was never drawn
    rec.skeleton = row
    rec.skeleton_dirty = True


def _on_refinement(rec: _Recorded, row: Row) -> None:
    rec.counters.skipped += len(rec.ghost_dirty)
    rec.ghost_rows.clear()
    rec.ghost_dirty.clear()
    rec.ghosts_reset = True
    rec.last_failed = None


def _on_stream(rec: _Recorded, row: Row) -> None:
    rec.counters.evaluations += 1
    outputs = row.get("outputs")
    if outputs is None:
        rec.last_failed = row
        return
    if not outputs:  # a test that passed: nothing sampled
        return
    key = str(row.get("cg_key"))
    rows = rec.ghost_rows
    if rows.pop(key, None) is not None and key in rec.ghost_dirty:
        rec.counters.skipped += 1
    rows[key] = row
    rec.ghost_dirty.add(key)
    if len(rows) > MAX_GHOSTS:
        oldest = next(iter(rows))
        del rows[oldest]
        if oldest in rec.ghost_dirty:
            rec.ghost_dirty.discard(oldest)
            rec.counters.skipped += 1


def _on_failed(rec: _Recorded, row: Row) -> None:
    rec.counters.failures += 1
    rec.failures.append((row, rec.last_failed))


def _on_feasibility(rec: _Recorded, row: Row) -> None:
    rec.tally[str(row.get("cg_key"))] = (int(row["attempts"]), int(row["successes"]))
    rec.tally_dirty = True


def _on_solved(rec: _Recorded, row: Row) -> None:
    rec.counters.solved = True


# ---------------------------------------------------------------------- the panel
class _Panel:
    """The GUI side: counters, the skeleton's actions, failures, the tally (markdown)."""

    def __init__(self, gui: Any) -> None:
        self.folder = gui.add_folder("Live run")
        with self.folder:
            self.counters = gui.add_markdown("waiting for events")
            self.skeleton = gui.add_markdown("")
            self.failures = gui.add_markdown("")
            self.tally = gui.add_markdown("")
        self._texts: dict[str, str] = {}
        self._failures_shown = -1

    def _set(self, handle: Any, key: str, text: str) -> None:
        if self._texts.get(key) != text:
            self._texts[key] = text
            handle.content = text

    def update(
        self,
        c: Counters,
        skeleton: tuple[int, list[str]] | None,
        failures: list[Failure],
        tally: dict[str, tuple[int, int]] | None,
    ) -> None:
        status = "solved" if c.solved else "running"
        lines = [
            f"**{status}** · {c.elapsed:.1f} s",
            f"expansions {c.expansions} · skeletons {c.skeletons} ·"
            f" stream evaluations {c.evaluations} · failed refinements {c.failures}",
        ]
        if c.skipped:
            lines.append(f"*{c.skipped} events superseded before they were drawn (throttled)*")
        self._set(self.counters, "counters", "  \n".join(lines))
        if skeleton is not None:
            sid, actions = skeleton
            text = f"**skeleton {sid}**\n\n" + "\n".join(
                f"{i + 1}. `{a}`" for i, a in enumerate(actions)
            )
            self._set(self.skeleton, "skeleton", text)
        if len(failures) != self._failures_shown:
            self._failures_shown = len(failures)
            rows = [
                f"- skeleton {f.skeleton_id}, action {f.action_index + 1}:"
                f" {f.stream or 'no stream'} ({', '.join(f.bodies) or '-'})"
                for f in failures[-MAX_FAILURES_DRAWN:]
            ]
            self._set(self.failures, "failures", "**failed refinements**\n\n" + "\n".join(rows))
        if tally is not None:
            worst = sorted(
                ((a - s, k) for k, (a, s) in tally.items() if a > s), key=lambda x: (-x[0], x[1])
            )[:TALLY_ROWS]
            text = "**failures per CG key**\n\n" + "\n".join(f"- {n} × `{k}`" for n, k in worst)
            self._set(self.tally, "tally", text)

    def remove(self) -> None:
        self.folder.remove()
