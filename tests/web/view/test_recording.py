"""A run's recording is one self-contained HTML file: it fetches nothing from anywhere (no
http(s) resource but 127.0.0.1), opens from disk in Chromium and draws the scene;
``GET /runs/{id}/recording`` serves it (404 for an unknown run, 409 when headless)."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from lazytamp.db import queries
from lazytamp.db.connection import Database
from lazytamp.domains.hooks import Drawing
from lazytamp.domains.registry import get_domain
from lazytamp.server.app import create_app
from lazytamp.server.config import ServerConfig
from lazytamp.web.view.recording import FRAME, MAX_SLEEP, frames, record_html

pytest.importorskip("viser")

RESOURCE = re.compile(
    r"""(?:src|href)\s*=\s*["']?(https?://[^"'\s>]+)|url\(\s*["']?(https?://[^"')]+)"""
)


@pytest.fixture(scope="module")
def clutter():
    plugin = get_domain("rearrangement")
    return plugin.generate("clutter", "test", 1, seed=5)[0].model_dump(mode="json")


@pytest.fixture(scope="module")
def recording(clutter) -> str:
    plugin = get_domain("rearrangement")
    return record_html(plugin.draw(plugin.check(_doc(clutter))))


def _doc(data):
    from lazytamp.domains.registry import ProblemDocument

    return ProblemDocument.model_validate(data)


def test_the_html_is_self_contained(recording: str):
    assert "__VISER_EMBED_DATA__" in recording
    outside = [
        u
        for m in RESOURCE.finditer(recording)
        for u in m.groups()
        if u and not u.startswith(("http://127.0.0.1", "https://127.0.0.1"))
    ]
    assert outside == []


def test_frames_follow_the_runs_clock():
    events = [{"t": t} for t in (0.0, 0.01, 0.06, 0.07, 5.0)]
    out = list(frames(events))
    assert [len(f) for _, f in out] == [2, 2, 1]
    assert out[0][0] == pytest.approx(0.06) and out[1][0] == MAX_SLEEP and out[2][0] == FRAME


def red(img: np.ndarray) -> int:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(((r > g + 60) & (r > b + 60)).sum())


def _open(browser, path: Path) -> tuple[np.ndarray, list[str]]:
    """The recording at ``path`` opened from disk with the network cut: (a picture of its
    canvas once the red table shows, or after 30 s; the URLs it tried to reach)."""
    from tests.web.test_view3d import picture

    context = browser.new_context(viewport={"width": 900, "height": 700})
    reached: list[str] = []

    def route(r):
        if r.request.url.startswith(("file://", "data:", "blob:")):
            return r.continue_()
        reached.append(r.request.url)
        return r.abort()

    context.route("**/*", route)
    try:
        page = context.new_page()
        page.goto(path.as_uri())
        canvas = page.locator("canvas").first
        canvas.wait_for(state="visible", timeout=30000)
        deadline = time.monotonic() + 30
        img = picture(canvas.screenshot())
        while red(img) < 1000 and time.monotonic() < deadline:
            time.sleep(0.5)
            img = picture(canvas.screenshot())
        return img, reached
    finally:
        context.close()


def test_the_recording_opens_from_disk_and_draws(browser, recording: str, tmp_path: Path):
    scene, empty = tmp_path / "scene.html", tmp_path / "empty.html"
    scene.write_text(recording)
    empty.write_text(record_html(Drawing(bodies=())))
    img, reached = _open(browser, scene)
    blank, _ = _open(browser, empty)
    assert reached == []
    assert img.shape == blank.shape
    changed = float((np.abs(img - blank).max(axis=-1) > 24).mean())
    assert changed > 0.02 and red(img) - red(blank) > 500, (changed, red(img), red(blank))


def test_the_route_serves_it(tmp_path: Path, clutter):
    config = ServerConfig(db_path=tmp_path / "r.db", workers=1, token=None)
    db = Database(config.db_path)
    with db.write() as conn:
        pid = queries.insert_problem(conn, clutter)
        _, (run,) = queries.create_batch(conn, [(pid, "{}", 0)], 60.0)
    db.close()
    with TestClient(create_app(config)) as c:
        r = c.get(f"/runs/{run}/recording")
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
        assert f'filename="run-{run}.html"' in r.headers["content-disposition"]
        assert "__VISER_EMBED_DATA__" in r.text
        assert c.get(f"/runs/{run + 100}/recording").status_code == 404
    headless = ServerConfig(db_path=config.db_path, workers=1, token=None, headless=True)
    with TestClient(create_app(headless)) as c:
        r = c.get(f"/runs/{run}/recording")
        assert r.status_code == 409 and "headless" in r.json()["detail"]
    assert json.loads(json.dumps(clutter))  # the document stayed plain JSON
