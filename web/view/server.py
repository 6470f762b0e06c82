"""The 3D view's server: one viser server beside the REST API, a scene per browser tab.

viser runs its own HTTP + websocket server on its own port (bound to 127.0.0.1; port 0 takes
a free one); the workbench page embeds it in an iframe.  Each tab is one viser client with its
own scene: the page asks for a problem or a run through the websocket's path, since viser's
client sends the server nothing of its own URL but connects to the websocket its ``websocket``
query parameter names.  ``view_url`` builds such an address
(``http://H:P/?websocket=ws://H:P/run/7``); a tab opened without one (or to switch) chooses with
the "Show" controls in its panel.

A run's tab draws the run's problem and hands the client to the live view
(``lazytamp.web.view.live.LiveView``: ``feed(rows)`` records event rows, ``flush()`` draws);
one timer thread reads each watched run's new events from the store and feeds and flushes
the live views, at most 20 times a second: at once when the server's event hub announces that
a watched run's events were stored (``EventHub.add_listener``), and every ``POLL`` seconds
for every tab in any case (catch-up; every ``TICK`` when there is no hub, as for a file); a
flush's messages go to the client as one window.  Without that module the panel says the live
view is not available.  Once the run is solved (live, when it finishes, or at once for a
finished run) the tab's panel offers the plan's playback (``lazytamp.web.view.playback``); a
problem shown with a plan (``plans``: ``lazytamp view PROBLEM PLAN``) offers it too.  A
problem's tab (not a run's) can pose the problem by dragging its objects
(``lazytamp.web.view.posing``) when the source can store an edit (``ProblemStore``); each
stored edit goes to ``edits``, which the page polls, and redraws the other tabs that show the
problem.  viser's GUI callbacks run on a thread pool, so a client's state is changed under its
lock only.  Given a ``ViewMetrics`` (``lazytamp.web.view.metrics``), every tick records what it
drew and when (``metrics_snapshot``).
"""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import logging
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol, runtime_checkable
from urllib.parse import parse_qs, urlsplit

import numpy as np

from lazytamp.domains.hooks import Drawing, Vec3
from lazytamp.domains.registry import CheckedDocument, DomainPlugin, UnsupportedHook, load_document
from lazytamp.web.view.metrics import ViewMetrics
from lazytamp.web.view.posing import EditLog, Posing, movable
from lazytamp.web.view.scene import SceneHandles, build_scene

if TYPE_CHECKING:
    import viser

    from lazytamp.db.connection import Database

log = logging.getLogger("lazytamp.view")

Kind = Literal["problem", "run"]
TICK = 0.05  # s: the shortest gap between two rounds of live-view flushes (20 a second)
POLL = 0.5  # s between reads of the store for every tab when a hub announces new events
EVENTS_PER_TICK = 20_000  # most stored events read for one run in one tick
LIVE_MODULE = "lazytamp.web.view.live"
RESULT_POLL = 0.5  # s between looks at whether a watched run has finished


@dataclass(frozen=True)
class RunResult:
    """Where a run stands for the view: ``finished`` (no more events will come) and, for a
    solved run, its ``plan`` (the domain's plan document; None otherwise)."""

    finished: bool
    plan: Any = None


class SceneSource(Protocol):
    """Where the view reads problems and runs: the store, or a file for ``lazytamp view``."""

    def problem(self, problem_id: int) -> dict[str, Any] | None:
        """The problem document, None when there is none."""
        ...

    def run_problem(self, run_id: int) -> int | None:
        """The id of the run's problem, None when there is no such run."""
        ...

    def events(self, run_id: int, since: int, limit: int) -> list[dict[str, Any]]:
        """Stored event rows with ``seq >= since``, oldest first (each with ``kind`` and
        ``seq``)."""
        ...

    def run_result(self, run_id: int) -> RunResult | None:
        """Whether the run has finished and its plan when solved; None when there is no
        such run."""
        ...


@runtime_checkable
class ProblemStore(Protocol):
    """A source that can store an edited problem document (the 3D view's posing)."""

    def save_problem(self, problem_id: int, document: dict[str, Any]) -> int:
        """Store a checked edit of problem ``problem_id``; the id of the problem holding it
        (a new one when ``problem_id`` keeps the document its runs were made on)."""
        ...


class Announcer(Protocol):
    """What announces a run's newly stored events (the server's ``EventHub``)."""

    def add_listener(self, listener: Callable[[int], None]) -> None: ...

    def remove_listener(self, listener: Callable[[int], None]) -> None: ...


class LiveHook(Protocol):
    """What the view server asks of a live view."""

    def feed(self, rows: list[dict[str, Any]]) -> None: ...

    def flush(self) -> None: ...

    def remove(self) -> None:
        """Take what it drew out of the scene and the panel."""
        ...


@dataclass
class DatabaseSource:
    """The store of a running server (each thread reads on its own connection)."""

    db: Database

    def problem(self, problem_id: int) -> dict[str, Any] | None:
        from lazytamp.db import queries

        row = queries.get_problem(self.db.read(), problem_id)
        return None if row is None else dict(row["document"])

    def run_problem(self, run_id: int) -> int | None:
        from lazytamp.db import queries

        row = queries.get_run(self.db.read(), run_id)
        return None if row is None else int(row["problem_id"])

    def save_problem(self, problem_id: int, document: dict[str, Any]) -> int:
        from lazytamp.db import queries

        with self.db.write() as conn:
            saved = queries.edit_problem(conn, problem_id, document)
        if saved is None:
            raise LookupError(f"problem {problem_id} is gone")
        return saved

    def events(self, run_id: int, since: int, limit: int) -> list[dict[str, Any]]:
        from lazytamp.db import queries

        out = []
        for seq, kind, payload in queries.events_since(self.db.read(), run_id, since, limit):
            row = json.loads(payload)
            row["kind"], row["seq"] = kind, seq
            out.append(row)
        return out

    def run_result(self, run_id: int) -> RunResult | None:
        from lazytamp.db import queries
        from lazytamp.db.schema import TERMINAL_STATUSES

        row = queries.get_run(self.db.read(), run_id)
        if row is None:
            return None
        solved = row["status"] == "solved"
        return RunResult(row["status"] in TERMINAL_STATUSES, row.get("plan") if solved else None)


def view_url(host: str, port: int, kind: Kind | None = None, ident: int | None = None) -> str:
    """The address of the view; with ``kind``/``ident``, one that shows that problem or run."""
    base = f"http://{host}:{port}/"
    if kind is None or ident is None:
        return base
    return f"{base}?websocket=ws://{host}:{port}/{kind}/{ident}"


def requested_view(path: str | None) -> tuple[Kind, int] | None:
    """What a websocket path asks to show: ``/run/7``, ``/problem/3``, ``/?run=7`` or
    ``/?problem=3``; None for anything else."""
    if not path:
        return None
    parts = urlsplit(path)
    query = parse_qs(parts.query)
    segments = [s for s in parts.path.split("/") if s]
    for kind in ("run", "problem"):
        values = query.get(kind) or (
            segments[1:2] if len(segments) == 2 and segments[0] == kind else []
        )
        if values and values[0].isdigit():
            return ("run" if kind == "run" else "problem"), int(values[0])
    return None


@dataclass
class ClientView:
    """One browser tab: what it shows and its live view."""

    client: viser.ClientHandle
    lock: threading.Lock = field(default_factory=threading.Lock)
    handles: SceneHandles | None = None
    drawing: Drawing | None = None
    checked: CheckedDocument[Any] | None = None
    plugin: DomainPlugin[Any] | None = None
    showing: tuple[Kind, int] | None = None
    live: LiveHook | None = None
    posing: Posing | None = None  # the drag controls of a problem's tab
    ghost_arm: Any = None  # the live view's translucent robot (``ghost.UrdfGhostArm``)
    run_id: int | None = None
    seq: int = 0  # the next event to read
    playback: Any = None  # the plan's playback (``lazytamp.web.view.playback.Playback``)
    next_poll: float | None = None  # when to look whether the run finished (None: done)
    note: Any = None  # the panel's markdown line
    text: str = ""  # what it says

    def say(self, text: str) -> None:
        self.text = text
        if self.note is not None:
            self.note.content = text

    def note_text(self) -> str:
        return self.text


def quiet() -> contextlib.redirect_stdout[io.StringIO]:
    """Swallow what viser prints on start and stop (a banner on stdout; the server logs its
    own line instead)."""
    return contextlib.redirect_stdout(io.StringIO())


def _client_path(server: viser.ViserServer, client: viser.ClientHandle) -> str | None:
    """The path the client's websocket connected to (None when viser hides it)."""
    try:
        request = server._websock_server._live_connections[client.client_id].request
    except (AttributeError, KeyError):
        return None
    return None if request is None else str(request.path)


class ViewServer:
    """One viser server and its clients, each showing a problem or a run from ``source``."""

    def __init__(
        self,
        source: SceneSource,
        port: int = 0,
        host: str = "127.0.0.1",
        plans: Mapping[int, Any] | None = None,
        metrics: ViewMetrics | None = None,
        hub: Announcer | None = None,
    ) -> None:
        import viser

        self.source = source
        self.plans = dict(plans or {})  # problem id -> a plan to play back with it
        self.metrics = metrics
        self.hub = hub
        self._wake = threading.Event()
        self._published: set[int] = set()  # runs with new stored events since the last round
        self._published_lock = threading.Lock()
        self.host = host
        with quiet():
            self.server = viser.ViserServer(host=host, port=port, label="lazytamp", verbose=False)
        self.port = int(self.server.get_port())
        self._clients: dict[int, ClientView] = {}
        self.edits = EditLog()  # the posing's stored edits, for the page to follow
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._timer = threading.Thread(target=self._run_timer, name="view-timer", daemon=True)
        self._timer.start()
        if hub is not None:
            hub.add_listener(self._on_published)

    @property
    def url(self) -> str:
        return view_url(self.host, self.port)

    def stop(self) -> None:
        if self.hub is not None:
            self.hub.remove_listener(self._on_published)
        self._stop.set()
        self._wake.set()
        self._timer.join(timeout=2)
        with quiet():
            self.server.stop()

    def clients(self) -> list[ClientView]:
        with self._lock:
            return list(self._clients.values())

    def metrics_snapshot(self, since: int = 0, ticks_since: int = 0) -> dict[str, Any] | None:
        """What ``metrics`` measured (latencies from index ``since``, tick durations from
        ``ticks_since``), the CPU time of the threads that draw (this timer, viser's websocket
        thread) and the runs each tab follows; None without metrics."""
        if self.metrics is None:
            return None
        ws = getattr(self.server, "_websock_server", None)
        threads = [self._timer, getattr(ws, "_server_thread", None)]
        out = self.metrics.snapshot(since, [t for t in threads if t is not None], ticks_since)
        out["watching"] = [v.run_id for v in self.clients() if v.live is not None]
        return out

    # -- clients --------------------------------------------------------------------------

    def _connect(self, client: viser.ClientHandle) -> None:
        view = ClientView(client)
        with self._lock:
            self._clients[client.client_id] = view
        self._add_controls(view)
        wanted = requested_view(_client_path(self.server, client))
        if wanted is None:
            view.say("Choose a problem or a run to show.")
        else:
            self.show(view, *wanted)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            view = self._clients.pop(client.client_id, None)
        if view is not None and view.playback is not None:
            view.playback.pause()

    def _add_controls(self, view: ClientView) -> None:
        gui = view.client.gui
        with gui.add_folder("Show"):
            kind = gui.add_dropdown("what", ("problem", "run"), initial_value="problem")
            ident = gui.add_number("id", initial_value=1, min=1, step=1)
            button = gui.add_button("show")
        view.note = gui.add_markdown("")
        record = gui.add_button("download recording")

        @button.on_click
        def _(_: Any) -> None:
            self.show(view, "run" if kind.value == "run" else "problem", int(ident.value))

        @record.on_click
        def _(_: Any) -> None:
            self.send_recording(view)

    def send_recording(self, view: ClientView) -> None:
        """Send the tab the recording of the run it shows (a note when it shows none)."""
        from lazytamp.web.view.recording import NotRecordable, record_run

        if view.showing is None or view.showing[0] != "run":
            view.say("Show a run to record it.")
            return
        run_id = view.showing[1]
        try:
            html = record_run(self.source, run_id)
        except NotRecordable as exc:
            html, why = None, str(exc)
        else:
            why = "no such run"
        if html is None:
            view.say(f"Run {run_id} cannot be recorded: {why}.")
            return
        view.client.send_file_download(f"run-{run_id}.html", html.encode())

    def show(self, view: ClientView, kind: Kind, ident: int) -> None:
        """Make ``view``'s tab show problem or run ``ident`` (a note when there is none)."""
        problem_id = ident if kind == "problem" else self.source.run_problem(ident)
        document = None if problem_id is None else self.source.problem(problem_id)
        if document is None:
            view.say(f"There is no {kind} {ident}.")
            return
        try:
            checked, plugin = load_document(document)
        except ValueError as exc:
            view.say(f"Problem {problem_id} cannot be drawn: {exc}")
            return
        view.showing = (kind, ident)
        if not self.show_problem(view.client, checked, plugin):
            return
        if kind == "run":
            self.attach_live(view.client, ident, plugin)
            with view.lock:
                view.next_poll = time.monotonic()
            return
        if ident in self.plans:
            self.attach_playback(view.client, self.plans[ident], plugin)
        if problem_id is not None:
            self.attach_posing(view.client, problem_id, plugin)

    def _view_of(self, client: viser.ClientHandle) -> ClientView:
        with self._lock:
            view = self._clients.get(client.client_id)
            if view is None:  # a client this server did not see connect (tests)
                view = self._clients[client.client_id] = ClientView(client)
            return view

    def show_problem(
        self, client: viser.ClientHandle, checked: CheckedDocument[Any], plugin: DomainPlugin[Any]
    ) -> bool:
        """Draw the problem in ``client``'s scene (replacing what it showed, live view
        included); False, with a note, when its domain draws nothing."""
        view = self._view_of(client)
        try:
            drawing = plugin.draw(checked)
        except UnsupportedHook:
            drawing = None
        with view.lock:
            if view.live is not None:
                view.live.remove()  # the previous run's ghosts and panel
            view.live, view.run_id, view.seq, view.next_poll = None, None, 0, None
            if view.ghost_arm is not None:
                view.ghost_arm.remove()
                view.ghost_arm = None
            if view.playback is not None:
                view.playback.remove()
                view.playback = None
            if view.posing is not None:
                view.posing.remove()
                view.posing = None
            if view.handles is not None:
                view.handles.remove()
                view.handles = None
            view.drawing, view.checked, view.plugin = drawing, checked, plugin
            if drawing is None:
                view.say(f"Domain {plugin.name!r} has no 3D drawing.")
                return False
            view.handles = build_scene(client, drawing)
            aim_camera(client, drawing)
            view.say(f"**{drawing.title or checked.name}** ({plugin.name})")
        return True

    def attach_live(
        self, client: viser.ClientHandle, run_id: int, plugin: DomainPlugin[Any] | None = None
    ) -> bool:
        """Follow run ``run_id``'s events in ``client``'s live view (drawn over the scene
        ``show_problem`` drew); False, with a note, when there is no live view module."""
        view = self._view_of(client)
        factory = live_view_factory()
        with view.lock:
            view.run_id, view.seq = run_id, 0
            if factory is None:
                view.say(f"Run {run_id}: live view not available.")
                return False
            kwargs: dict[str, Any] = {}
            if view.drawing is not None and any(b.shape == "urdf" for b in view.drawing.bodies):
                from lazytamp.web.view.ghost import UrdfGhostArm

                arm = view.ghost_arm = kwargs["ghost_arm"] = UrdfGhostArm(client, view.drawing)
                threading.Thread(target=arm.prepare, name="view-ghost-arm", daemon=True).start()
            view.live = factory(
                client.scene, client.gui, view.drawing, plugin, view.checked, **kwargs
            )
        return True

    def attach_playback(
        self, client: viser.ClientHandle, plan: Any, plugin: DomainPlugin[Any]
    ) -> bool:
        """Offer ``plan``'s playback in ``client``'s panel, over the scene ``show_problem``
        drew; False, with a note, when it cannot play back."""
        from lazytamp.web.view.playback import PlaybackUnavailable, plan_playback

        view = self._view_of(client)
        with view.lock:
            if view.handles is None or view.drawing is None or view.checked is None:
                return False
            if view.playback is not None:
                view.playback.remove()
            order = None if view.note is None else float(view.note.order) + 0.5
            try:  # right below the tab's title line, above the live view's panel
                view.playback = plan_playback(
                    client.gui, view.handles, view.drawing, plugin, view.checked, plan, order=order
                )
            except PlaybackUnavailable as exc:
                view.playback = None
                view.say(f"{view.text}  \nNo playback: {exc}")
                return False
            if view.ghost_arm is not None:
                view.ghost_arm.hide()  # the last sampled conf would stand in the plan's way
        return True

    def attach_posing(
        self, client: viser.ClientHandle, problem_id: int, plugin: DomainPlugin[Any]
    ) -> bool:
        """Let ``client``'s tab pose problem ``problem_id`` (drawn by ``show_problem``) by
        dragging its objects; False when the source stores no edits or the domain has no
        object to drag."""
        view = self._view_of(client)
        source = self.source
        with view.lock:
            if not isinstance(source, ProblemStore) or view.handles is None:
                return False
            if view.checked is None or not movable(plugin, view.checked):
                return False
            view.posing = Posing(
                client,
                view.handles,
                problem_id,
                view.checked,
                plugin,
                source.save_problem,
                view.say,
                view.lock,
                lambda problem, saved: self._saved(view, problem, saved),
            )
            view.say(f"{view.text}  \nDrag an object to pose it; each drop is saved.")
        return True

    def _saved(self, view: ClientView, problem: int, saved: int) -> None:
        """After ``view`` stored an edit of ``problem`` (in ``saved``): log it, and redraw the
        other tabs that show the problem when it was changed in place."""
        self.edits.add(problem, saved)
        with view.lock:
            view.showing = ("problem", saved)
            if view.posing is not None:
                view.checked, view.drawing = view.posing.checked, view.posing.drawing
        if saved != problem:
            return
        for other in self.clients():
            if other is not view and other.showing == ("problem", problem):
                self.show(other, "problem", problem)

    # -- the timer ------------------------------------------------------------------------

    def _on_published(self, run_id: int) -> None:
        """The hub stored events of ``run_id`` (called in its thread: only takes note)."""
        with self._published_lock:
            self._published.add(run_id)
        self._wake.set()

    def _run_timer(self) -> None:
        poll = TICK if self.hub is None else POLL
        last_round = last_poll = 0.0
        while True:
            self._wake.wait(max(0.0, poll - (time.monotonic() - last_poll)))
            if self._stop.wait(max(0.0, TICK - (time.monotonic() - last_round))):
                return
            self._wake.clear()
            with self._published_lock:
                runs, self._published = self._published, set()
            last_round = time.monotonic()
            everyone = last_round - last_poll >= poll
            if everyone:
                last_poll = last_round
            for view in self.clients():
                if everyone or view.run_id in runs:
                    try:
                        self.tick(view)
                    except Exception:  # a broken view must not stop the others
                        log.exception("live view of run %s failed", view.run_id)

    def tick(self, view: ClientView) -> int:
        """Feed ``view``'s live view the run's new events and let it draw (and, now and then,
        look whether the run has finished); how many events it got."""
        started = time.time()
        with view.lock:
            rows: list[dict[str, Any]] = []
            if view.live is not None and view.run_id is not None:
                rows = self.source.events(view.run_id, view.seq, EVENTS_PER_TICK)
                if rows:
                    view.seq = int(rows[-1]["seq"]) + 1
                    view.live.feed(rows)
                atomic = getattr(view.client, "atomic", None)  # one window of messages per flush
                with contextlib.nullcontext() if atomic is None else atomic():
                    view.live.flush()
            due = view.next_poll is not None and time.monotonic() >= view.next_poll
        if self.metrics is not None:
            self.metrics.record(rows, started, time.time())
        if due:
            self._poll_result(view)
        return len(rows)

    def _poll_result(self, view: ClientView) -> None:
        """Look whether ``view``'s run has finished; once it has, stop looking and, when it
        is solved, offer its playback."""
        run_id = view.run_id
        result = None if run_id is None else self.source.run_result(run_id)
        with view.lock:
            if view.run_id != run_id or view.next_poll is None:
                return  # the tab moved on meanwhile
            if result is not None and not result.finished:
                view.next_poll = time.monotonic() + RESULT_POLL
                return
            view.next_poll = None
            plugin = view.plugin
        if result is not None and result.plan is not None and plugin is not None:
            # building the timeline takes a while (the plan's trajectories, forward kinematics):
            # off the timer thread, so that the other tabs' live views keep being drawn
            threading.Thread(
                target=self.attach_playback,
                args=(view.client, result.plan, plugin),
                name="view-playback",
                daemon=True,
            ).start()


def camera_pose(drawing: Drawing) -> tuple[Vec3, Vec3] | None:
    """A camera (position, look-at point) above one corner of the drawing's bodies, far
    enough back to see them all; None for an empty drawing."""
    if not drawing.bodies:
        return None
    points = np.array([b.position for b in drawing.bodies], dtype=float)
    half = np.array([b.size if b.shape == "box" else (0, 0, 0) for b in drawing.bodies]) / 2
    low, high = (points - half).min(axis=0), (points + half).max(axis=0)
    centre = (low + high) / 2
    reach = max(float(np.linalg.norm(high - low)), 0.5)
    position = centre + reach * np.array([0.55, -0.55, 0.45])
    return _vec(position), _vec(centre)


def _vec(v: np.ndarray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def aim_camera(client: viser.ClientHandle, drawing: Drawing) -> None:
    """Point ``client``'s camera at the drawing (``camera_pose``)."""
    camera = getattr(client, "camera", None)
    pose = camera_pose(drawing)
    if camera is None or pose is None:
        return
    camera.position = pose[0]
    camera.look_at = pose[1]  # after the position, which moves look_at along


def live_view_factory() -> Callable[..., LiveHook] | None:
    """``LiveView`` of the live-view module, None when that module is not installed."""
    try:
        module = importlib.import_module(LIVE_MODULE)
    except ImportError:
        return None
    factory: Callable[..., LiveHook] = module.LiveView
    return factory


def start_view(
    db: Database, port: int = 0, metrics: bool = False, hub: Announcer | None = None
) -> ViewServer:
    """The server's 3D view over its store, on ``port`` (0: a free one), woken by ``hub``'s
    announcements, measuring itself with ``metrics``; logs its address and loads the domains'
    models on a background thread."""
    from lazytamp.web.view.models import start_preload

    measure = ViewMetrics() if metrics else None
    view = ViewServer(DatabaseSource(db), port, metrics=measure, hub=hub)
    log.info("3D view: %s", view.url)
    start_preload()  # the domains' robot models, before the first tab asks
    return view
