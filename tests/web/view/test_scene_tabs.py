"""Tabs opened at once (viser builds each one's scene on its thread pool) load a robot's model
one at a time: the first loads it, the others find it cached, instead of each loading its own
copy of the meshes (hundreds of MB each)."""

from __future__ import annotations

import threading
import time
from typing import Any

import pytest

from lazytamp.domains.registry import get_domain

viser = pytest.importorskip("viser")

from lazytamp.web.view import scene  # noqa: E402


def test_scenes_built_at_once_load_the_robot_one_at_a_time(monkeypatch):
    plugin = get_domain("rearrangement")
    drawing = plugin.draw(plugin.check(plugin.generate("clutter", "test", 1, seed=3)[0]))
    assert any(b.shape == "urdf" for b in drawing.bodies)
    real = scene._load_urdf
    inside, most = 0, 0
    count = threading.Lock()

    def load(path: str) -> Any:
        nonlocal inside, most
        with count:
            inside += 1
            most = max(most, inside)
        time.sleep(0.3)  # a load takes seconds: long enough for the others to arrive
        try:
            return real(path)
        finally:
            with count:
                inside -= 1

    monkeypatch.setattr(scene, "_load_urdf", load)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        threads = [
            threading.Thread(
                target=scene.build_scene, args=(server, drawing), kwargs={"root": f"/tab{i}"}
            )
            for i in range(3)
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        assert most == 1
    finally:
        server.stop()
