"""The workbench page's 3D tab embeds the server's viser view of the selected problem, and in
headless Chromium (software WebGL) the embedded canvas draws the scene within 20 s: its pixels
differ from the blank frame of the view with nothing chosen, and the red table's colour is
among them."""

from __future__ import annotations

import dataclasses
import io
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.server.conftest import live_server
from tests.web.workbench_page import loopback_only, server_config

pytest.importorskip("viser")

STATE_JS = "/static/js/state.js"
DRAW_WITHIN = 20.0  # s from the server's drawing to the picture in software WebGL


def picture(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int16)


def red(img: np.ndarray) -> int:
    """Pixels clearly red (the red table's colour, however lit)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(((r > g + 60) & (r > b + 60)).sum())


def changed(img: np.ndarray, blank: np.ndarray) -> float:
    """The share of pixels unlike the blank frame's."""
    if img.shape != blank.shape:
        return 1.0
    return float((np.abs(img - blank).max(axis=-1) > 24).mean())


def test_the_embedded_view_draws_the_problem(browser, tmp_path: Path) -> None:
    config = dataclasses.replace(server_config(tmp_path), headless=False)
    with live_server(config) as url:
        with httpx.Client(base_url=url, timeout=60) as c:
            port = c.get("/workbench/config").json()["viser_port"]
            r = c.post(
                "/problems/generate",
                json={"domain": "rearrangement", "family": "clutter", "split": "test", "count": 1},
            )
            (problem,) = r.json()["ids"]
        context = browser.new_context(viewport={"width": 1200, "height": 900})
        context.route("**/*", loopback_only)
        try:
            page = context.new_page()
            page.goto(url + "/")
            page.wait_for_function("document.body.dataset.ready === 'true'", timeout=20000)
            page.click("[data-tab=view3d]")  # nothing chosen yet: viser's empty view
            view = page.frame_locator("[data-testid=viser-frame]")
            view.locator("text=Choose a problem or a run").wait_for(timeout=30000)
            canvas = view.locator("canvas").first
            blank = picture(canvas.screenshot())
            page.evaluate(
                "([src, id]) => import(src).then((m) => m.emit('problem', id))", [STATE_JS, problem]
            )
            src = page.locator("[data-testid=viser-frame]").get_attribute("src") or ""
            assert src.endswith(f":{port}/problem/{problem}"), src
            view.locator("text=(rearrangement)").wait_for(timeout=60000)  # the server drew it
            canvas.wait_for(state="visible", timeout=30000)
            deadline = time.monotonic() + DRAW_WITHIN
            share, reds = 0.0, 0
            while time.monotonic() < deadline:
                img = picture(canvas.screenshot())
                share, reds = changed(img, blank), red(img) - red(blank)
                if share > 0.02 and reds > 500:
                    break
                time.sleep(0.5)
            else:
                page.screenshot(path=str(tmp_path / "view3d.png"))
                pytest.fail(f"no scene drawn: {share:.3f} of the pixels changed, {reds} more red")
        finally:
            context.close()
