"""Playback of a solved run in the workbench's embedded 3D view, in headless Chromium (software
WebGL): the view of a solved rearrangement run offers the plan's playback in its panel, and
moving the time slider moves the arm: two screenshots of the embedded canvas, before and after,
differ."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.server.conftest import live_server, wait_runs
from tests.web.test_view3d import STATE_JS, picture
from tests.web.workbench_page import generate, server_config

pytest.importorskip("viser")

DRAW_WITHIN = 30.0  # s from the server's drawing to a settled picture in software WebGL


def moved(a: np.ndarray, b: np.ndarray) -> float:
    """The share of pixels that differ clearly between two pictures of the same size."""
    return float((np.abs(a - b).max(axis=-1) > 24).mean())


def settled(canvas, timeout: float) -> np.ndarray:
    """A picture of ``canvas`` once two in a row (half a second apart) are alike."""
    deadline = time.monotonic() + timeout
    last = picture(canvas.screenshot())
    while time.monotonic() < deadline:
        time.sleep(0.5)
        img = picture(canvas.screenshot())
        if img.shape == last.shape and moved(img, last) < 0.001:
            return img
        last = img
    return last


def test_moving_the_time_slider_moves_the_arm(browser, tmp_path: Path) -> None:
    config = dataclasses.replace(server_config(tmp_path), headless=False)
    with live_server(config) as url:
        with httpx.Client(base_url=url, timeout=60) as c:
            (problem,) = generate(c, "rearrangement", "random", split="test", count=1, seed=3)
            (run,) = c.post("/runs", json={"problem": problem, "time_limit": 30}).json()["runs"]
            (done,) = wait_runs(c, [run])
            assert done["status"] == "solved", done
        context = browser.new_context(viewport={"width": 1400, "height": 900})
        context.route(
            "**/*",
            lambda route: (
                route.continue_()
                if route.request.url.startswith("http://127.0.0.1")
                else route.abort()
            ),
        )
        try:
            page = context.new_page()
            page.goto(url + "/")
            page.wait_for_function("document.body.dataset.ready === 'true'", timeout=20000)
            page.click("[data-tab=view3d]")
            page.evaluate(
                "([src, id]) => import(src).then((m) => m.emit('run', id))", [STATE_JS, run]
            )
            view = page.frame_locator("[data-testid=viser-frame]")
            view.locator("text=Next action").wait_for(timeout=60000)  # playback offered
            canvas = view.locator("canvas >> visible=true").first  # not the GUI's 0 x 0 one
            before = settled(canvas, DRAW_WITHIN)
            thumb = view.locator("[role=slider]").first
            thumb.scroll_into_view_if_needed()
            track = thumb.locator("xpath=..").bounding_box()
            assert track is not None
            page.mouse.click(track["x"] + 0.55 * track["width"], track["y"] + track["height"] / 2)
            after = settled(canvas, DRAW_WITHIN)
            share = moved(after, before)
            page.locator("[data-testid=viser-frame]").screenshot(path=tmp_path / "playback.png")
            print(f"{share:.4f} of the canvas changed")
            assert share > 0.003, f"the picture did not change: {share:.4f} of the pixels"
            assert float(thumb.get_attribute("aria-valuenow") or 0) > 0
        finally:
            context.close()
