"""The 3-D view's robot models, loaded once per process and ahead of the first tab.

Drawing a URDF body (``lazytamp.web.view.scene``) costs two things besides sending it: parsing
the URDF with its meshes (yourdfpy, about a second for the Panda) and encoding each link's mesh
as GLB for the browser (``viser.extras.ViserUrdf`` exports every textured mesh anew for each
scene it draws: PNG-encoding the textures took about 1.5 s per tab for the Panda).  Both are
the same for every tab: ``load_urdf`` (in the scene module) keeps the parsed model and
``cached_meshes`` wraps a viser target so that each link's GLB is encoded once per model file.
``preload`` does both for the models the installed domains draw (their ``drawing_models``
hook), and ``start_preload`` runs it on a background thread when the view server starts, so the
first tab does not wait for it.
"""

from __future__ import annotations

import io
import logging
import threading
import time
from collections.abc import Iterable
from typing import Any

log = logging.getLogger("lazytamp.view")

_GLB: dict[tuple[str, str], bytes] = {}  # (model file, node name below its root) -> GLB bytes


class _CachingScene:
    """A viser scene whose ``add_mesh_trimesh`` reuses the GLB of the same node of the same
    model file (everything else goes to the real scene)."""

    def __init__(self, scene: Any, model: str, root: str) -> None:
        self._scene, self._model, self._root = scene, model, root

    def add_mesh_trimesh(self, name: str, mesh: Any, **kwargs: Any) -> Any:
        below = name[len(self._root) :] if name.startswith(self._root) else name
        key = (self._model, below)
        glb = _GLB.get(key)
        if glb is None:
            with io.BytesIO() as buffer:
                mesh.export(buffer, file_type="glb")
                glb = _GLB[key] = buffer.getvalue()
        return self._scene.add_glb(name, glb_data=glb, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._scene, name)


class _CachingTarget:
    """A viser server or client whose ``scene`` is a ``_CachingScene``."""

    def __init__(self, target: Any, model: str, root: str) -> None:
        self._target = target
        self.scene = _CachingScene(target.scene, model, root)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._target, name)


def cached_meshes(target: Any, model: str, root: str) -> Any:
    """``target`` (a viser server or client) for a ``ViserUrdf`` of model file ``model`` drawn
    under node ``root``: each link's mesh is encoded once per model file."""
    return _CachingTarget(target, model, root)


class _Nothing:
    """A scene node that is drawn nowhere (what ``preload`` draws into)."""

    visible = True

    def __getattr__(self, name: str) -> Any:
        return lambda *args, **kwargs: _Nothing()


class _NoScene:
    def __getattr__(self, name: str) -> Any:
        return lambda *args, **kwargs: _Nothing()


class _NoTarget:
    scene = _NoScene()


def preload(paths: Iterable[str]) -> float:
    """Parse each URDF file in ``paths`` with its meshes and encode its links' meshes, as the
    first drawing of it would; the seconds it took."""
    from viser.extras import ViserUrdf

    from lazytamp.web.view.scene import _URDF_LOCK, load_urdf

    t0 = time.perf_counter()
    for path in dict.fromkeys(paths):
        urdf = load_urdf(path)
        root = "/preload"
        with _URDF_LOCK:
            ViserUrdf(
                cached_meshes(_NoTarget(), path, root), urdf_or_path=urdf, root_node_name=root
            )
    return time.perf_counter() - t0


def domain_models() -> list[str]:
    """The model files the installed domains' drawings use (each domain's ``drawing_models``)."""
    from lazytamp.domains.registry import domain_names, get_domain

    paths: list[str] = []
    for name in domain_names():
        try:
            paths += get_domain(name).drawing_models()
        except Exception:  # a domain that cannot load is the user's to see when chosen
            log.exception("domain %s: its models could not be listed", name)
    return paths


def start_preload(paths: Iterable[str] | None = None) -> threading.Thread:
    """``preload`` (by default of ``domain_models()``) on a daemon thread, started; it logs
    how long it took."""

    def run() -> None:
        try:
            seconds = preload(domain_models() if paths is None else paths)
        except Exception:  # the view still draws, only the first tab waits
            log.exception("preloading the 3D view's models failed")
        else:
            log.info("3D view: models loaded in %.1f s", seconds)

    thread = threading.Thread(target=run, name="view-preload", daemon=True)
    thread.start()
    return thread
