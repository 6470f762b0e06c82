"""The 3D view in real Chromium: two tabs watching a run and a problem at once each see only
their own scene (the panel names its own problem; the client's scene tree holds its own
bodies, none of the other scene's); and a drag stored by the view reaches the page's editor (the page polls
``GET /workbench/edits`` and reloads the problem)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import httpx
import pytest

from lazytamp.domains.rearrangement.document import parse_scene
from lazytamp.domains.registry import ProblemDocument, get_domain
from lazytamp.server.app import create_app
from tests.server.conftest import serve_app
from tests.web.view.conftest import FakeClient
from tests.web.workbench_page import loopback_only, open_page, server_config

pytest.importorskip("viser")

SHOWN_WITHIN = 60_000  # ms from a tab's load to the server's scene in its panel


def document(name: str, blocks: tuple[str, ...]) -> dict[str, Any]:
    """A rearrangement problem ``name`` whose blocks, named ``blocks``, stand on the purple
    table; goal: the first on the green table."""
    plugin = get_domain("rearrangement")
    scene = plugin.new_scene()
    scene["blocks"] = [{"name": b, "pose": [0, 0, 0, 0]} for b in blocks]
    for b in blocks:
        scene = plugin.place(scene, b, "purple")
    doc = {
        "domain": "rearrangement",
        "name": name,
        "scene": scene,
        "goal": [["on", blocks[0], "green"]],
    }
    return plugin.check_document(ProblemDocument.model_validate(doc)).model_dump(mode="json")


def nodes_when(tab: Any, node: str) -> set[str]:
    """The scene node names of ``tab``'s viser client (its scene tree, which the client keeps
    on ``window.__viserSceneTree``) once ``node`` is among them."""
    tree = "Object.keys(window.__viserSceneTree?.getState() ?? {})"
    tab.wait_for_function(f"(n) => {tree}.includes(n)", arg=node, timeout=SHOWN_WITHIN)
    return set(tab.evaluate(f"() => {tree}"))


def test_two_tabs_each_see_only_their_own_scene(browser, tmp_path: Path) -> None:
    config = dataclasses.replace(server_config(tmp_path), headless=False)
    app = create_app(config)
    with serve_app(app) as url, httpx.Client(base_url=url, timeout=60) as c:
        port = c.get("/workbench/config").json()["viser_port"]
        alpha = c.post("/problems", json=document("alpha", ("a1", "onlyalpha"))).json()["id"]
        beta = c.post("/problems", json=document("beta", ("b1", "onlybeta"))).json()["id"]
        r = c.post("/runs", json={"problem": beta, "time_limit": 30})
        assert r.status_code in (200, 201), r.text
        (run,) = r.json()["runs"]
        base = f"http://127.0.0.1:{port}/?websocket=ws://127.0.0.1:{port}"
        context = browser.new_context(viewport={"width": 1000, "height": 700})
        context.route("**/*", loopback_only)
        try:
            problem_tab, run_tab = context.new_page(), context.new_page()
            problem_tab.goto(f"{base}/problem/{alpha}")
            run_tab.goto(f"{base}/run/{run}")
            # both open at once: each panel names its own problem
            problem_tab.get_by_text("alpha (rearrangement)").wait_for(timeout=SHOWN_WITHIN)
            run_tab.get_by_text("beta (rearrangement)").wait_for(timeout=SHOWN_WITHIN)
            assert problem_tab.get_by_text("beta (rearrangement)").count() == 0
            assert run_tab.get_by_text("alpha (rearrangement)").count() == 0
            # each tab's client holds its own scene nodes and none of the other's
            alpha_nodes = nodes_when(problem_tab, "/scene/bodies/onlyalpha")
            beta_nodes = nodes_when(run_tab, "/scene/bodies/onlybeta")
            assert "/scene/bodies/onlybeta" not in alpha_nodes
            assert "/scene/bodies/onlyalpha" not in beta_nodes
            # the problem's tab may drag its blocks, the run's may not
            assert {"/scene/posing/a1", "/scene/posing/onlyalpha"} <= alpha_nodes
            assert not any(n.startswith("/scene/posing") for n in beta_nodes)
            # the server keeps one scene per tab: the problem's tab may drag, the run's not
            views = {v.showing: v for v in app.state.view.clients()}
            assert set(views) == {("problem", alpha), ("run", run)}
            assert views[("problem", alpha)].posing is not None
            assert views[("run", run)].posing is None
            names = {k: set(v.handles.nodes) for k, v in views.items()}
            assert "onlyalpha" in names[("problem", alpha)] - names[("run", run)]
            assert "onlybeta" in names[("run", run)] - names[("problem", alpha)]
        except BaseException:
            for i, tab in enumerate(context.pages):
                tab.screenshot(path=str(tmp_path / f"tab-{i}.png"))
            raise
        finally:
            context.close()


def test_a_drag_in_the_view_reaches_the_pages_editor(browser, tmp_path: Path) -> None:
    config = dataclasses.replace(server_config(tmp_path), headless=False)
    app = create_app(config)
    with serve_app(app) as url, httpx.Client(base_url=url, timeout=60) as c:
        doc = document("gamma", ("g1", "g2"))
        pid = c.post("/problems", json=doc).json()["id"]
        with open_page(browser, url, tmp_path / "screens") as p:
            p.emit("problem", pid)
            x_field = p.page.locator('[data-field="scene.blocks[0].pose[0]"]')
            x_field.wait_for(timeout=20_000)
            before = float(x_field.input_value())
            view = app.state.view
            state = view._view_of(FakeClient(view.server, 4242))
            view.show(state, "problem", pid)
            green = parse_scene(doc["scene"]).table("green")
            assert green is not None
            (_, gy), x = green.center_xy, round(green.center_xy[0] + 0.05, 4)
            control = state.posing.controls["g1"]
            control.position, control.wxyz = (x, gy, 1.0), (1.0, 0.0, 0.0, 0.0)
            for phase in ("start", "update", "end"):
                state.posing.on_event(SimpleNamespace(target=control, phase=phase))
            assert "Moved g1 onto green" in state.note_text()
            p.page.wait_for_function(
                "(v) => Number(document.querySelector("
                "'[data-field=\"scene.blocks[0].pose[0]\"]').value) === v",
                arg=x,  # the editor shows 4 decimals
                timeout=20_000,
            )
            assert float(x_field.input_value()) != before
            message = p.page.locator("[data-testid=editor-message]").text_content() or ""
            assert f"problem {pid} was changed in the 3D view" in message
