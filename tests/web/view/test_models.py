"""The view's models loaded once (web/view/models.py): each link's mesh of a URDF is encoded as
GLB once per model file however many scenes draw it, into the same scene nodes as the direct
path; ``preload`` leaves nothing to encode for the first scene; the installed domains name the
models their drawings use."""

from __future__ import annotations

from typing import Any

import pytest
import trimesh

from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.web.view import models
from lazytamp.web.view.scene import build_scene

pytest.importorskip("viser")


@pytest.fixture
def exports(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Every GLB export of a trimesh mesh from now on (a fresh mesh cache)."""
    monkeypatch.setattr(models, "_GLB", {})
    seen: list[str] = []
    export = trimesh.Trimesh.export

    def counted(self: Any, *args: Any, **kwargs: Any) -> Any:
        seen.append(str(kwargs.get("file_type")))
        return export(self, *args, **kwargs)

    monkeypatch.setattr(trimesh.Trimesh, "export", counted)
    return seen


def _drawing() -> Any:
    doc = PLUGIN.generate("clutter", "test", 1, 0)[0]
    return PLUGIN.draw(PLUGIN.check(doc))


def _glb_nodes(server: Any, root: str) -> dict[str, int]:
    """The GLB nodes under ``root`` in ``server``'s scene: name below root -> bytes."""
    out = {}
    for name, handle in server.scene._handle_from_node_name.items():
        glb = getattr(handle, "glb_data", None)
        if name.startswith(root + "/") and glb is not None:
            out[name[len(root) :]] = len(glb)
    return out


def test_each_link_is_encoded_once_for_every_scene(server: Any, exports: list[str]) -> None:
    drawing = _drawing()
    first = build_scene(server, drawing, root="/models_a")
    n = len(exports)
    assert n > 10 and set(exports) == {"glb"}  # the Panda's links
    second = build_scene(server, drawing, root="/models_b")
    try:
        assert len(exports) == n  # nothing encoded again
        a, b = _glb_nodes(server, "/models_a"), _glb_nodes(server, "/models_b")
        assert len(a) == n and a == b
    finally:
        first.remove()
        second.remove()


def test_preload_leaves_nothing_to_encode(server: Any, exports: list[str]) -> None:
    paths = models.domain_models()
    assert PLUGIN.drawing_models()[0] in paths
    assert models.preload(paths) > 0
    n = len(exports)
    assert n > 10
    handles = build_scene(server, _drawing(), root="/models_c")
    try:
        assert len(exports) == n
        assert len(_glb_nodes(server, "/models_c")) == n
    finally:
        handles.remove()
