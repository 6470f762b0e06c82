"""The live view (web/view/live.py) fed a recorded Clutter run's events, as the server stores
them, draws the ghosts and red highlights those events call for; its throttle keeps it within
1 s of a synthetic 10,000-events-per-second stream.  A real viser server, no browser."""

from __future__ import annotations

import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import pytest

from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.domains.view import GhostConf, GhostPath, GhostPose
from lazytamp.web.view.live import GHOST_ARM_INTERVAL, MAX_FAILURES_DRAWN, MAX_GHOSTS, RED, LiveView
from tests.web.view.conftest import Recorded

PLACEMENTS = ("sample-table-place", "sample-block-place")
MOTIONS = ("plan-pick-motion", "plan-place-motion")


@pytest.fixture(scope="module")
def run(clutter_run: Recorded) -> tuple[Any, list[dict[str, Any]]]:
    return clutter_run.checked, clutter_run.rows


def _view(server: Any, checked: Any) -> LiveView:
    return LiveView(server.scene, server.gui, PLUGIN.draw(checked), PLUGIN, checked)


def _replay(view: LiveView, rows: list[dict[str, Any]], chunk: int = 40) -> None:
    for i in range(0, len(rows), chunk):
        view.feed(rows[i : i + chunk])
        view.flush()


def _position(pose: list[float]) -> tuple[float, ...]:
    """The position of a pose as the events carry it, ``[x, y, z, qx, qy, qz, qw]``
    (independently of the plugin's parser)."""
    assert isinstance(pose, list) and len(pose) == 7, pose
    return tuple(float(x) for x in pose[:3])


def _last_refinement(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """cg key -> the latest successful, value-producing evaluation since the last refinement
    started."""
    start = max(i for i, r in enumerate(rows) if r["kind"] == "refinement_started")
    latest: dict[str, dict[str, Any]] = {}
    for r in rows[start:]:
        if r["kind"] == "stream_evaluated" and r["outputs"]:
            latest.pop(r["cg_key"], None)
            latest[r["cg_key"]] = r
    return dict(list(latest.items())[-MAX_GHOSTS:])


def test_replayed_run_draws_the_ghosts_its_events_sample(server: Any, run: Any) -> None:
    checked, rows = run
    view = _view(server, checked)
    try:
        _replay(view, rows)
        expected = _last_refinement(rows)
        placements = {k: r for k, r in expected.items() if r["stream"] in PLACEMENTS}
        iks = {k: r for k, r in expected.items() if r["stream"] == "inverse-kinematics"}
        motions = {k: r for k, r in expected.items() if r["stream"] in MOTIONS}
        assert placements and iks and motions
        drawn = {k: g for k, g in view.ghosts.items() if g}
        assert set(drawn) == set(placements) | set(iks) | set(motions)
        for key, r in placements.items():
            (ghost,) = view.ghosts[key]
            assert isinstance(ghost, GhostPose) and ghost.body == r["inputs"][0]
            assert ghost.position == pytest.approx(_position(r["outputs"][0]))
            (name,) = view.ghost_nodes(key)
            assert tuple(view.nodes[name].position) == pytest.approx(ghost.position, abs=1e-6)
            assert view.nodes[name].opacity < 1
        for key, r in iks.items():
            (ghost,) = view.ghosts[key]
            assert isinstance(ghost, GhostConf)
            assert ghost.joints == pytest.approx(r["outputs"][1])
            assert len(view.ghost_nodes(key)) == 2  # the stick arm and the hand frame
        for key in motions:
            (ghost,) = view.ghosts[key]
            assert isinstance(ghost, GhostPath) and len(ghost.points) >= 2
        boxes = [n for n in view.nodes if n.startswith("/live/ghosts/") and n.count("/") == 4]
        assert len(boxes) == len(placements)
    finally:
        view.remove()


def _expected_failures(rows: list[dict[str, Any]]) -> list[tuple[int, int, str, set[str]]]:
    """Per failed refinement: skeleton, action index, the last failed stream before it and the
    bodies involved (the action's block and the stream's object inputs)."""
    out = []
    last: dict[str, Any] | None = None
    for r in rows:
        if r["kind"] == "refinement_started":
            last = None
        elif r["kind"] == "stream_evaluated" and r["outputs"] is None:
            last = r
        elif r["kind"] == "refinement_failed":
            assert last is not None
            block = r["action"].strip("()").split()[1]
            objects = {v for v in last["inputs"] if isinstance(v, str) and not v.startswith("#")}
            out.append((r["skeleton_id"], r["action_index"], last["stream"], {block} | objects))
    return out


def test_replayed_run_draws_each_failed_refinement_in_red(server: Any, run: Any) -> None:
    checked, rows = run
    view = _view(server, checked)
    try:
        _replay(view, rows)
        scene_objects = {b.name for b in checked.scene.blocks} | {
            t.name for t in checked.scene.tables
        }
        expected = [
            (s, a, stream, bodies & scene_objects)
            for s, a, stream, bodies in _expected_failures(rows)
        ]
        got = [(f.skeleton_id, f.action_index, f.stream, set(f.bodies)) for f in view.failures]
        assert got == expected
        drawing = PLUGIN.draw(checked)
        for i, (_, _, _, bodies) in enumerate(expected[-MAX_FAILURES_DRAWN:]):
            n = len(expected) - min(len(expected), MAX_FAILURES_DRAWN) + i
            red = {
                name.rsplit("/", 1)[1]
                for name in view.nodes
                if name.startswith(f"/live/failures/{n}/")
                and not name.endswith(("/label", "/target"))
            }
            assert red == bodies
            for body in bodies:
                handle = view.nodes[f"/live/failures/{n}/{body}"]
                assert tuple(handle.color) == RED
                assert tuple(handle.position) == pytest.approx(drawing.body(body).position)
        assert "failed refinements" in view._panel._texts["failures"]
    finally:
        view.remove()


def test_replayed_run_counts_and_lists_the_latest_skeleton(server: Any, run: Any) -> None:
    checked, rows = run
    view = _view(server, checked)
    try:
        _replay(view, rows)
        kinds = Counter(r["kind"] for r in rows)
        c = view.counters
        assert (c.expansions, c.skeletons, c.evaluations, c.failures) == (
            kinds["node_expanded"],
            kinds["skeleton_found"],
            kinds["stream_evaluated"],
            kinds["refinement_failed"],
        )
        assert c.solved and c.elapsed == pytest.approx(rows[-1]["t"] - rows[0]["t"])
        last = [r for r in rows if r["kind"] == "skeleton_found"][-1]
        assert view.skeleton == (last["skeleton_id"], last["actions"])
        text = view._panel._texts["skeleton"]
        assert all(a in text for a in last["actions"])
        places = [a for a in last["actions"] if a.split()[0] in ("(place", "(stack")]
        assert len(view.nodes["/live/skeleton/arrows"].points) == len(places)
        tally = view._panel._texts["tally"]
        worst: Counter[str] = Counter()
        for r in rows:
            if r["kind"] == "feasibility_updated":
                worst[r["cg_key"]] = r["attempts"] - r["successes"]
        assert worst.most_common(1)[0][0] in tally
    finally:
        view.remove()


def _synthetic(rows: list[dict[str, Any]], n: int, offset: int) -> list[dict[str, Any]]:
    """``n`` rows cycled from a recorded run, stamped now; value-producing evaluations get fresh
    CG keys so that ghosts keep being superseded."""
    now = time.time()
    out = []
    for i in range(n):
        r = dict(rows[(offset + i) % len(rows)])
        r["t"] = now
        if r["kind"] == "stream_evaluated" and r["outputs"]:
            r["cg_key"] = f"{r['cg_key']}#{(offset + i) % 500}"
        out.append(r)
    return out


@dataclass
class Throttled:
    """What ``feed_and_flush`` saw: the events fed, the flushes, and after each flush that had
    drawn something the lag behind the newest event drawn and the scene's node count."""

    fed: int = 0
    flushes: int = 0
    lags: list[float] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)


def feed_and_flush(
    view: LiveView, rows: list[dict[str, Any]], rate: int, seconds: float, tick: float = 0.02
) -> Throttled:
    """Feed ``view`` synthetic rows at ``rate`` events per second for ``seconds`` on a thread
    of its own while a 20 Hz timer flushes it, then flush once more."""
    out = Throttled()
    done = threading.Event()

    def feeder() -> None:
        start = time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds:
            due = int(elapsed * rate) - out.fed
            if due > 0:
                view.feed(_synthetic(rows, due, out.fed))
                out.fed += due
            time.sleep(tick)
        done.set()

    thread = threading.Thread(target=feeder)
    try:
        thread.start()
        while not done.is_set():
            time.sleep(0.05)  # a 20 Hz timer
            view.flush()
            out.flushes += 1
            if view.drawn_t is not None:
                out.lags.append(time.time() - view.drawn_t)
                out.sizes.append(len(view.nodes))
        thread.join()
        view.flush()
        out.flushes += 1
    finally:
        done.set()
        thread.join()
    return out


@pytest.mark.slow
@pytest.mark.timeout(60)
def test_throttle_keeps_within_one_second_of_10000_events_per_second(server: Any, run: Any) -> None:
    checked, rows = run
    view = _view(server, checked)
    rate, seconds = 10_000, 3.0
    try:
        run_ = feed_and_flush(view, rows, rate, seconds)
        assert run_.fed >= 0.9 * rate * seconds
        assert view.counters.events == run_.fed
        assert run_.lags and max(run_.lags) < 1.0, f"max lag {max(run_.lags):.3f} s"
        assert max(run_.sizes) <= 3 * MAX_GHOSTS + 4 * MAX_FAILURES_DRAWN + 40
        assert view.counters.skipped > 0
        assert "superseded" in view._panel._texts["counters"]
    finally:
        view.remove()


def test_a_failed_place_is_red_where_the_skeleton_puts_the_block(server: Any, run: Any) -> None:
    """Synthetic rows: a one-block skeleton whose place fails at its table; the next
    refinement drops the first one's ghosts."""
    checked, _ = run
    block = checked.scene.blocks[0]
    table = checked.scene.tables[1]
    place = f"(place {block.name} #o4 {table.name} #o0 #o1 #o5 #o6 #o7)"
    pose = "Pose(pos=(0.1, 0.2, 0.3), quat=(0.0, 0.0, 0.0, 1.0))"
    rows = [
        {
            "kind": "skeleton_found",
            "t": 1.0,
            "skeleton_id": 0,
            "node_id": 3,
            "cg": [],
            "actions": [f"(pick {block.name} p_{block.name} red #o0 q_init #o1 #o2 #o3)", place],
        },
        {"kind": "refinement_started", "t": 1.1, "skeleton_id": 0},
        {
            "kind": "stream_evaluated",
            "t": 1.2,
            "skeleton_id": 0,
            "stream": "sample-table-place",
            "cg_key": "k1",
            "inputs": [block.name, table.name],
            "outputs": [pose],
            "error": None,
        },
        {
            "kind": "stream_evaluated",
            "t": 1.3,
            "skeleton_id": 0,
            "stream": "test-cfree-pose",
            "cg_key": "k2",
            "inputs": [block.name, pose, "x9", pose],
            "outputs": None,
            "error": None,
        },
        {
            "kind": "refinement_failed",
            "t": 1.4,
            "skeleton_id": 0,
            "action_index": 1,
            "action": place,
        },
    ]
    view = _view(server, checked)
    try:
        view.feed(rows)
        view.flush()
        assert view.ghost_nodes("k1")
        (failure,) = view.failures
        assert (failure.stream, failure.bodies) == ("test-cfree-pose", (block.name,))
        drawing = PLUGIN.draw(checked)
        top = drawing.body(table.name)
        expected_z = top.position[2] + top.size[2] / 2 + block.dims[2] / 2
        target = view.nodes["/live/failures/0/target"]
        assert tuple(target.color) == RED
        assert tuple(target.position) == pytest.approx((*top.position[:2], expected_z))
        view.feed([{"kind": "refinement_started", "t": 2.0, "skeleton_id": 1}])
        view.flush()
        assert view.ghost_nodes("k1") == [] and not view.ghosts
    finally:
        view.remove()


class FakeArm:
    def __init__(self) -> None:
        self.shown: list[tuple[str, tuple[float, ...]]] = []
        self.hidden = 0

    def show(self, robot: str, joints: Any) -> None:
        self.shown.append((robot, tuple(joints)))

    def hide(self) -> None:
        self.hidden += 1


def test_the_ghost_arm_shows_the_newest_sampled_conf(server: Any, run: Any) -> None:
    checked, rows = run
    arm = FakeArm()
    view = LiveView(server.scene, server.gui, PLUGIN.draw(checked), PLUGIN, checked, ghost_arm=arm)
    try:
        _replay(view, rows)
        time.sleep(GHOST_ARM_INTERVAL + 0.05)  # re-posed at most this often: then the newest
        view.flush()
        start = max(i for i, r in enumerate(rows) if r["kind"] == "refinement_started")
        iks = [
            r
            for r in rows[start:]
            if r["kind"] == "stream_evaluated" and r["stream"] == "inverse-kinematics"
            if r["outputs"]
        ]
        assert arm.shown and arm.shown[-1] == ("panda", pytest.approx(tuple(iks[-1]["outputs"][1])))
        view.feed([{"kind": "refinement_started", "t": rows[-1]["t"] + 1, "skeleton_id": 9}])
        view.flush()
        assert arm.hidden == 1 and view.arm_conf is None
    finally:
        view.remove()


class CountingScene:
    """The server's scene API, counting the ghost nodes it makes (``add_*`` calls)."""

    def __init__(self, scene: Any) -> None:
        self.scene = scene
        self.made: Counter[str] = Counter()

    def __getattr__(self, name: str) -> Any:
        make = getattr(self.scene, name)
        if not name.startswith("add_"):
            return make

        def counted(node: str, **kwargs: Any) -> Any:
            if "/ghosts/" in node:
                self.made[node] += 1
            return make(node, **kwargs)

        counted.__name__ = name
        return counted


class CountingView(LiveView):
    """A live view that counts the ghost nodes it draws (made or drawn over)."""

    ghost_draws = 0

    def _put(self, name: str, make: Any, **kwargs: Any) -> Any:
        self.ghost_draws += 1
        return super()._put(name, make, **kwargs)


def _drawn_ghosts(view: LiveView) -> dict[str, list[tuple[str, tuple[float, ...]]]]:
    """cg key -> its drawn nodes (relative to the slot) and their positions."""
    out = {}
    for key in view.ghosts:
        names = view.ghost_nodes(key)
        rel = [n.split("/", 4)[-1] for n in names]
        out[key] = [(r, tuple(view.nodes[n].position)) for r, n in zip(rel, names, strict=True)]
    return out


def test_ghosts_are_drawn_over_in_place_and_end_as_drawn_afresh(server: Any, run: Any) -> None:
    checked, rows = run
    scene = CountingScene(server.scene)
    view = CountingView(scene, server.gui, PLUGIN.draw(checked), PLUGIN, checked, prefix="/a")
    fresh = LiveView(server.scene, server.gui, PLUGIN.draw(checked), PLUGIN, checked, prefix="/b")
    try:
        _replay(view, rows, chunk=5)
        _replay(fresh, rows, chunk=len(rows))
        made, drawn = sum(scene.made.values()), view.ghost_draws
        assert made > 0 and made < drawn / 2, (made, drawn)  # most draws change nodes in place
        got, want = _drawn_ghosts(view), _drawn_ghosts(fresh)
        assert got.keys() == want.keys()
        for key in want:
            assert [r for r, _ in got[key]] == [r for r, _ in want[key]]
            for (_, p), (_, q) in zip(got[key], want[key], strict=True):
                assert p == pytest.approx(q, abs=1e-6)
        ghosts = [n for n in view.nodes if "/ghosts/" in n]
        assert all(view.nodes[n].visible for n in ghosts)
        assert all(not h.visible for h in view._spare.values())
        assert not set(view._spare) & set(view.nodes)
    finally:
        view.remove()
        fresh.remove()
    assert not view.nodes and not view._spare


class CountingPlugin:
    """The rearrangement plugin, counting its ``ghosts_of_stream`` calls."""

    def __init__(self) -> None:
        self.calls = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(PLUGIN, name)

    def ghosts_of_stream(self, *args: Any) -> Any:
        self.calls += 1
        return PLUGIN.ghosts_of_stream(*args)


def test_tabs_of_one_run_compute_each_ghost_once(server: Any, run: Any) -> None:
    checked, rows = run
    plugin = CountingPlugin()
    again = PLUGIN.check(checked.document.model_copy(deep=True))  # an equal document, reloaded
    views = [
        LiveView(server.scene, server.gui, PLUGIN.draw(c), plugin, c, prefix=f"/tab{i}")  # type: ignore[arg-type]  # a stand-in
        for i, c in enumerate((checked, again))
    ]
    try:
        _replay(views[0], rows)
        first = plugin.calls
        _replay(views[1], rows)
        assert first > 0 and plugin.calls == first
        assert views[0].ghosts.keys() == views[1].ghosts.keys()
        for key, ghosts in views[0].ghosts.items():
            assert views[1].ghosts[key] == ghosts
    finally:
        for view in views:
            view.remove()
