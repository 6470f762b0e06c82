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
from tests.web.workbench_page import generate, loopback_only, server_config

pytest.importorskip("viser")

DRAW_WITHIN = 30.0  # s from the server's drawing to a settled picture in software WebGL


def moved(a: np.ndarray, b: np.ndarray) -> float:
    """The share of pixels that differ clearly between two pictures of the same size."""
    return float((np.abs(a - b).max(axis=-1) > 24).mean())


def shot(page, canvas) -> np.ndarray:
    """A picture of ``canvas``: the page's pixels in its box (no wait for a still element, which
    a slow software-rendered canvas may never be)."""
    box = canvas.bounding_box()
    assert box is not None, "the scene canvas is not on the page"
    return picture(page.screenshot(clip=box))


def settled(page, canvas, timeout: float) -> np.ndarray:
    """A picture of ``canvas`` once two in a row (half a second apart) are alike."""
    deadline = time.monotonic() + timeout
    last = shot(page, canvas)
    while time.monotonic() < deadline:
        time.sleep(0.5)
        img = shot(page, canvas)
        if img.shape == last.shape and moved(img, last) < 0.001:
            return img
        last = img
    return last


TAG_LARGEST = """cs => {
  const big = cs.filter((c) => c.width * c.height > 0)
    .sort((a, b) => b.width * b.height - a.width * a.height)[0];
  if (big) big.dataset.testid = "scene-canvas";
  return Boolean(big);
}"""


def scene_canvas(view, timeout: float = 30.0):
    """The embedded view's scene canvas: its largest (viser's GUI has a 0 x 0 one too)."""
    deadline = time.monotonic() + timeout
    while not view.locator("canvas").evaluate_all(TAG_LARGEST):
        assert time.monotonic() < deadline, "the view has no scene canvas"
        time.sleep(0.2)
    return view.locator("canvas[data-testid=scene-canvas]")


def test_moving_the_time_slider_moves_the_arm(browser, tmp_path: Path) -> None:
    config = dataclasses.replace(server_config(tmp_path), headless=False)
    with live_server(config) as url:
        with httpx.Client(base_url=url, timeout=60) as c:
            (problem,) = generate(c, "rearrangement", "random", split="test", count=1, seed=3)
            (run,) = c.post("/runs", json={"problem": problem, "time_limit": 30}).json()["runs"]
            (done,) = wait_runs(c, [run])
            assert done["status"] == "solved", done
        context = browser.new_context(viewport={"width": 1400, "height": 900})
        context.route("**/*", loopback_only)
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
            canvas = scene_canvas(view)
            before = settled(page, canvas, DRAW_WITHIN)
            thumb = view.locator("[role=slider]").first
            thumb.scroll_into_view_if_needed()
            track = thumb.locator("xpath=..").bounding_box()
            assert track is not None
            page.mouse.click(track["x"] + 0.55 * track["width"], track["y"] + track["height"] / 2)
            after = settled(page, canvas, DRAW_WITHIN)
            share = moved(after, before)
            frame = page.locator("[data-testid=viser-frame]").bounding_box()
            page.screenshot(path=str(tmp_path / "playback.png"), clip=frame)
            print(f"{share:.4f} of the canvas changed")
            assert share > 0.003, f"the picture did not change: {share:.4f} of the pixels"
            assert float(thumb.get_attribute("aria-valuenow") or 0) > 0
        finally:
            context.close()
