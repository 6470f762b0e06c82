"""Posing a problem by dragging in the 3D view (web/view/posing.py), without a browser: a
control's handler is called as viser calls it (an ``update``, then the ``end`` of the drag).
An accepted drop stands the block on the table top under it, turned about z only, and stores
the edited document; an overlap or a drop off every table is refused, springs the block back
and leaves the store as it was; a problem with runs keeps its document."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.domains.rearrangement.document import parse_scene
from lazytamp.domains.registry import ProblemDocument, get_domain
from lazytamp.web.view.posing import yaw_of
from lazytamp.web.view.server import ClientView, DatabaseSource, ViewServer
from tests.web.view.conftest import FakeClient

pytest.importorskip("viser")

PLUGIN = get_domain("rearrangement")


def document() -> dict[str, Any]:
    """b1 and b2 on the purple table, the blocker x1 on the green one; goal: b1 on green."""
    scene = PLUGIN.new_scene()
    scene["blocks"] = [
        {"name": n, "kind": k, "pose": [0, 0, 0, 0]}
        for n, k in (("b1", "block"), ("b2", "block"), ("x1", "blocker"))
    ]
    for name, support in (("b1", "purple"), ("b2", "purple"), ("x1", "green")):
        scene = PLUGIN.place(scene, name, support)
    doc = {
        "domain": "rearrangement",
        "name": "posed",
        "scene": scene,
        "goal": [["on", "b1", "green"]],
    }
    return PLUGIN.check_document(ProblemDocument.model_validate(doc)).model_dump(mode="json")


@pytest.fixture
def store(tmp_path):
    db = Database(tmp_path / "posing.db")
    with db.write() as conn:
        pid = queries.insert_problem(conn, document())
    yield db, pid
    db.close()


@pytest.fixture
def view(store):
    v = ViewServer(DatabaseSource(store[0]), port=0)
    yield v
    v.stop()


def shown(view: ViewServer, pid: int) -> ClientView:
    state = view._view_of(FakeClient(view.server, 77))  # type: ignore[arg-type]  # a stand-in
    view.show(state, "problem", pid)
    assert state.posing is not None, state.note_text()
    return state


def drag(state: ClientView, name: str, position: Any, wxyz: Any) -> None:
    """What viser does for a drag of ``name``'s control to ``position``/``wxyz``."""
    assert state.posing is not None
    control = state.posing.controls[name]
    control.position, control.wxyz = position, wxyz
    for phase in ("start", "update", "end"):
        state.posing.on_event(SimpleNamespace(target=control, phase=phase))


def stored(db: Database, pid: int) -> dict[str, Any]:
    row = queries.get_problem(db.read(), pid)
    assert row is not None
    return dict(row["document"])


def tilted(yaw: float, roll: float) -> np.ndarray:
    """viser's (w, x, y, z) for a turn of ``yaw`` about z, then ``roll`` about x."""
    cz, sz, cx, sx = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(roll / 2), math.sin(roll / 2)
    return np.array([cz * cx, cz * sx, sz * sx, sz * cx])


def test_only_the_placed_objects_get_controls(view, store):
    state = shown(view, store[1])
    assert state.posing is not None and set(state.posing.controls) == {"b1", "b2", "x1"}


def test_a_drop_stands_the_block_on_the_table_under_it_keeping_only_its_yaw(view, store):
    db, pid = store
    state = shown(view, pid)
    green = parse_scene(stored(db, pid)["scene"]).table("green")
    assert green is not None
    cx, cy = green.center_xy
    assert abs(yaw_of(tilted(0.6, 0.3)) - 0.6) < 1e-9
    drag(state, "b1", (cx + 0.1, cy - 0.05, green.top_z + 0.4), tilted(0.6, 0.3))
    b1 = parse_scene(stored(db, pid)["scene"]).block("b1")
    assert b1 is not None
    assert b1.pose[:2] == pytest.approx((cx + 0.1, cy - 0.05))
    assert b1.bottom == pytest.approx(green.top_z) and b1.pose[3] == pytest.approx(0.6)
    assert state.handles is not None and state.posing is not None
    node, control = state.handles.nodes["b1"], state.posing.controls["b1"]
    assert np.allclose(node.position, b1.pose[:3]) and np.allclose(control.position, b1.pose[:3])
    assert abs(yaw_of(node.wxyz) - 0.6) < 1e-9 and abs(node.wxyz[1]) < 1e-9  # no roll
    assert "Moved b1 onto green" in state.note_text()
    assert [(e.problem, e.saved) for e in view.edits.since(0)] == [(pid, pid)]
    # the goal outline of b1 on green stays on the green table top
    assert state.handles.goals[0].position[2] == pytest.approx(green.top_z + b1.dims[2] / 2)


def test_an_overlap_is_refused_and_springs_back(view, store):
    db, pid = store
    before = stored(db, pid)
    state = shown(view, pid)
    scene = parse_scene(before["scene"])
    b1, b2 = scene.block("b1"), scene.block("b2")
    assert b1 is not None and b2 is not None
    # beside b2's centre (toward b1, still over the purple table), into b2's footprint
    step = math.copysign(b2.dims[0] * 0.75, b1.pose[0] - b2.pose[0])
    drag(state, "b1", (b2.pose[0] + step, b2.pose[1], b2.pose[2]), (1.0, 0.0, 0.0, 0.0))
    assert "overlap 'b2'" in state.note_text()
    assert stored(db, pid) == before and not view.edits.since(0)
    assert state.handles is not None and state.posing is not None
    assert np.allclose(state.handles.nodes["b1"].position, b1.pose[:3])
    assert np.allclose(state.posing.controls["b1"].position, b1.pose[:3])


def test_a_drop_off_every_table_is_refused(view, store):
    db, pid = store
    before = stored(db, pid)
    state = shown(view, pid)
    b1 = parse_scene(before["scene"]).block("b1")
    assert b1 is not None
    drag(state, "b1", (5.0, 5.0, 0.5), (1.0, 0.0, 0.0, 0.0))
    assert "no table or block" in state.note_text()
    assert stored(db, pid) == before and not view.edits.since(0)
    assert state.handles is not None
    assert np.allclose(state.handles.nodes["b1"].position, b1.pose[:3])


def test_an_update_moves_the_body_along_but_stores_nothing(view, store):
    db, pid = store
    before = stored(db, pid)
    state = shown(view, pid)
    assert state.posing is not None and state.handles is not None
    control = state.posing.controls["b2"]
    control.position, control.wxyz = (0.1, 0.2, 0.3), tilted(0.2, 0.5)
    for phase in ("start", "update"):  # a drag under way
        state.posing.on_event(SimpleNamespace(target=control, phase=phase))
    node = state.handles.nodes["b2"]
    assert np.allclose(node.position, (0.1, 0.2, 0.3)) and abs(yaw_of(node.wxyz) - 0.2) < 1e-9
    assert abs(node.wxyz[1]) < 1e-9 and stored(db, pid) == before


def test_a_problem_with_runs_keeps_its_document_and_the_edit_is_a_new_problem(view, store):
    db, pid = store
    with db.write() as conn:
        queries.create_batch(conn, [(pid, "{}", 0)], 60.0)
    before = stored(db, pid)
    state = shown(view, pid)
    green = parse_scene(before["scene"]).table("green")
    assert green is not None
    cx, cy = green.center_xy
    drag(state, "b1", (cx + 0.1, cy, 1.0), (1.0, 0.0, 0.0, 0.0))
    assert stored(db, pid) == before
    (edit,) = view.edits.since(0)
    assert edit.problem == pid and edit.saved != pid
    assert parse_scene(stored(db, edit.saved)["scene"]).block("b1").pose[0] == pytest.approx(
        cx + 0.1
    )
    assert (
        state.showing == ("problem", edit.saved)
        and f"new problem {edit.saved}" in state.note_text()
    )
    # the next drag edits the new problem (it has no runs) in place
    drag(state, "b1", (cx + 0.12, cy, 1.0), (1.0, 0.0, 0.0, 0.0))
    assert [e.saved for e in view.edits.since(edit.seq)] == [edit.saved]


def test_a_runs_tab_has_no_drag_controls(view, store):
    db, pid = store
    with db.write() as conn:
        _, (run,) = queries.create_batch(conn, [(pid, "{}", 0)], 60.0)
    state = view._view_of(FakeClient(view.server, 78))  # type: ignore[arg-type]  # a stand-in
    view.show(state, "run", run)
    assert state.handles is not None and state.posing is None


def test_the_page_reads_the_stored_drags_from_the_api(tmp_path):
    from fastapi.testclient import TestClient

    from lazytamp.server.app import create_app
    from lazytamp.server.config import ServerConfig

    config = ServerConfig(db_path=tmp_path / "app.db", workers=1, token=None)
    with TestClient(create_app(config)) as c:
        assert c.get("/workbench/edits").json() == {"seq": 0, "edits": []}
        pid = c.post("/problems", json=document()).json()["id"]
        view = c.app.state.view  # type: ignore[attr-defined]  # the app's 3D view
        state = shown(view, pid)
        green = parse_scene(document()["scene"]).table("green")
        assert green is not None
        drag(state, "b1", (green.center_xy[0] + 0.1, green.center_xy[1], 1.0), (1, 0, 0, 0))
        assert c.get("/workbench/edits").json() == {
            "seq": 1,
            "edits": [{"seq": 1, "problem": pid, "saved": pid}],
        }
        assert c.get("/workbench/edits", params={"since": 1}).json() == {"seq": 1, "edits": []}
        assert c.get("/workbench/edits", params={"since": -1}).status_code == 422
        got = c.get(f"/problems/{pid}").json()["document"]["scene"]["blocks"][0]["pose"]
        assert got[0] == pytest.approx(green.center_xy[0] + 0.1)


def test_an_update_that_comes_after_its_drags_end_is_dropped(view, store):
    db, pid = store
    state = shown(view, pid)
    assert state.posing is not None and state.handles is not None
    drag(state, "b1", (5.0, 5.0, 0.5), (1.0, 0.0, 0.0, 0.0))  # refused: back where it was
    home = np.array(state.handles.nodes["b1"].position)
    control = state.posing.controls["b1"]
    control.position = (4.0, 4.0, 0.5)
    state.posing.on_event(SimpleNamespace(target=control, phase="update"))  # a late one
    assert np.allclose(state.handles.nodes["b1"].position, home)


def test_a_2d_domains_blocks_are_dragged_along_their_line(tmp_path):
    plugin = get_domain("pickplace2d")
    doc = plugin.generate("growing", "test", 1, 3)[0].model_dump(mode="json")
    db = Database(tmp_path / "line.db")
    with db.write() as conn:
        pid = queries.insert_problem(conn, doc)
    view = ViewServer(DatabaseSource(db), port=0)
    try:
        state = shown(view, pid)
        assert state.posing is not None and set(state.posing.controls) == {
            b["name"] for b in doc["scene"]["blocks"]
        }
        red = next(r for r in doc["scene"]["regions"] if r["name"] == "red")
        middle = (red["lo"] + red["hi"]) / 2
        name = doc["scene"]["blocks"][0]["name"]
        drag(state, name, (middle, 0.4, 0.9), tilted(0.5, 0.0))
        assert stored(db, pid)["scene"]["blocks"][0]["x"] == pytest.approx(middle)
        assert state.handles is not None
        node = state.handles.nodes[name]
        height = doc["scene"]["blocks"][0]["height"]
        assert np.allclose(node.position, (middle, 0.0, height / 2))  # on the floor, no y
        assert abs(yaw_of(node.wxyz)) < 1e-9
    finally:
        view.stop()
        db.close()
