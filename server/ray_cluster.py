"""Ray, the cluster engine behind the ``ray`` executors (``lazytamp evaluate --executor ray``,
``lazytamp serve --executor ray``): connecting to a cluster, and what a run ships with it.

Ray is an optional extra (``pip install 'lazytamp[ray]'``); nothing imports it until a ``ray``
executor is chosen, and then ``import_ray`` says how to install it when it is missing.  Every
node of the cluster must have the same lazytamp installed (its tasks import the planner and the
domains there); a run carries its problem document and solver configuration, and a learned
policy's checkpoint that is a file on the submitting machine travels with it as bytes
(``ShippedModel``), so nothing of a run is read from the submitting machine's disk on a node.
The paper's LAZY (Algorithm 1) runs unchanged in each task, one CPU per run.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

INSTALL_HINT = "the ray executor needs Ray: pip install 'lazytamp[ray]'"


class RayUnavailable(RuntimeError):
    """Ray is not installed, or its cluster cannot be reached; the message says which."""


def import_ray() -> Any:
    """The ``ray`` module, or RayUnavailable saying how to install it."""
    try:
        import ray
    except ImportError:
        raise RayUnavailable(INSTALL_HINT) from None
    return ray


def connect(address: str | None) -> Any:
    """Connect this process to the Ray cluster at ``address`` (``HOST:PORT`` of its head, a
    ``ray://HOST:PORT`` client address, or None/"auto": the cluster this machine's ``ray
    start`` joined); the ``ray`` module.  Connects once per process."""
    ray = import_ray()
    if ray.is_initialized():
        return ray
    try:
        ray.init(
            address=address or "auto",
            logging_level=logging.WARNING,
            log_to_driver=False,
        )
    except Exception as exc:  # ConnectionError, RuntimeError, ValueError, ray's own
        where = address or "auto (the cluster this machine joined)"
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise RayUnavailable(f"cannot connect to the Ray cluster at {where}: {first}") from None
    return ray


def warm_up(modules: list[str]) -> int:
    """A Ray task that imports ``modules`` in its worker process (which Ray then reuses for
    later tasks), so that the first runs do not pay for the imports; the worker's pid."""
    import importlib

    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError:
            pass  # the run that needs it says why
    return os.getpid()


def start_warm_up(ray: Any, modules: list[str], count: int) -> list[Any]:
    """Send ``count`` warm-up tasks (one CPU each, not waited for); their object refs."""
    remote = ray.remote(num_cpus=1, max_retries=0)(warm_up)
    return [remote.remote(modules) for _ in range(count)]


def cluster_cpus(ray: Any) -> int:
    """The CPUs of the connected cluster (at least 1)."""
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


@dataclass(frozen=True)
class ShippedModel:
    """A checkpoint file of the submitting machine, sent with the runs that use it."""

    name: str
    digest: str
    data: bytes


def ship_model(model: str | None) -> ShippedModel | None:
    """The checkpoint ``model`` names as bytes to send, when it is a file of this machine; None
    for no model, a packaged one (every node has it) or one that does not resolve (the run
    then says why, as a local run does)."""
    if model is None:
        return None
    from lazytamp.planner.policy.checkpoint import MODELS, CheckpointError, resolve_model

    try:
        path = resolve_model(model)
    except CheckpointError:
        return None
    if path.resolve().parent == MODELS.resolve():
        return None
    data = path.read_bytes()
    return ShippedModel(path.name, hashlib.sha256(data).hexdigest()[:16], data)


def unpack_model(shipped: ShippedModel) -> str:
    """On a node: the shipped checkpoint as a file there (kept by its digest, so the runs of
    one evaluation on a node write it once); its path."""
    folder = Path(tempfile.gettempdir()) / "lazytamp-models"
    path = folder / f"{shipped.digest}-{shipped.name}"
    if not path.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(shipped.data)
        os.replace(tmp, path)
    return str(path)
