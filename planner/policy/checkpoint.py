"""Checkpoints of the learned skeleton-search policy (paper, Section "Architecture and Training
of the Skeleton Search Policy"): the network's weights and a ``CheckpointInfo`` saying what they
are.

A checkpoint is a ``torch.save`` file of plain data: ``{"format": FORMAT, "info": <JSON text of
CheckpointInfo>, "state_dict": <the weights>}``.  ``load_model`` reads it with
``torch.load(weights_only=True)`` (no pickled code runs) and rebuilds the network from the
info's operators and hyperparameters; ``read_checkpoint_info`` reads the info alone without
torch (the file is a zip archive; its pickle is read with every torch class replaced by a stub
and no tensor loaded), which is what an upload check needs.  Either refuses a file that is no
torch checkpoint, no lazytamp policy checkpoint, misses a field of the info, or was trained on
another ``ENCODING_VERSION`` with a ``CheckpointError`` naming the file and the problem.

``resolve_model`` maps a model name to its file: ``"default"`` is the packaged checkpoint
``models/default.pt`` beside this module, another bare name a file in that folder, anything else
a path.
"""

from __future__ import annotations

import collections
import io
import json
import pickle
import zipfile
from dataclasses import asdict, dataclass, field, fields
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lazytamp.planner.policy.graph import EDGE_FEATURES, ENCODING_VERSION, NODE_FEATURES

if TYPE_CHECKING:
    from lazytamp.planner.policy.model import PolicyNetwork

FORMAT = "lazytamp.policy-checkpoint/1"
MODELS = Path(__file__).resolve().parent / "models"  # the packaged checkpoints
DEFAULT_MODEL = "default"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True)
class DataSummary:
    """What a checkpoint was trained on: the dataset files, the problems the demonstrations came
    from (each dataset's ``sources`` records) and how many examples went to each split."""

    datasets: tuple[str, ...] = ()
    sources: tuple[dict[str, Any], ...] = ()
    examples: int = 0
    training: int = 0
    validation: int = 0


@dataclass(frozen=True)
class ValidationFigures:
    """The kept weights' figures on the validation split (None without one: then on the
    training set) and the epoch they come from (1-based)."""

    loss: float | None = None
    top1: float | None = None
    best_epoch: int = 0
    training_loss: float | None = None
    training_top1: float | None = None


@dataclass(frozen=True)
class CheckpointInfo:
    """Everything about a checkpoint except its weights."""

    encoding_version: int
    operators: tuple[str, ...]
    hyperparameters: dict[str, Any]  # the network shape (NetworkShape) and the training settings
    data: DataSummary = field(default_factory=DataSummary)
    validation: ValidationFigures = field(default_factory=ValidationFigures)
    epochs: int = 0  # epochs run (early stopping may end before the requested number)
    seed: int = 0
    created: str = field(default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds"))
    node_features: tuple[str, ...] = NODE_FEATURES
    edge_features: tuple[str, ...] = EDGE_FEATURES

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str) -> CheckpointInfo:
        """The info of ``data`` (the JSON record); CheckpointError naming ``source`` and the
        field for a missing or mistyped one."""
        for name in ("encoding_version", "operators", "hyperparameters"):
            if name not in data:
                raise CheckpointError(f"{source}: checkpoint info: missing field {name!r}")
        try:
            info = cls(
                encoding_version=int(data["encoding_version"]),
                operators=tuple(str(o) for o in data["operators"]),
                hyperparameters=dict(data["hyperparameters"]),
                data=_build(DataSummary, data.get("data", {})),
                validation=_build(ValidationFigures, data.get("validation", {})),
                epochs=int(data.get("epochs", 0)),
                seed=int(data.get("seed", 0)),
                created=str(data.get("created", "")),
                node_features=tuple(data.get("node_features", NODE_FEATURES)),
                edge_features=tuple(data.get("edge_features", EDGE_FEATURES)),
            )
        except (TypeError, ValueError) as exc:
            raise CheckpointError(f"{source}: checkpoint info: {exc}") from None
        return info


def _build(cls: Any, data: Any) -> Any:
    """``cls(**data)`` for a dataclass record, tuples for its JSON lists; TypeError naming an
    unknown field."""
    if not isinstance(data, dict):
        raise TypeError(f"{cls.__name__} is {type(data).__name__}, not an object")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise TypeError(f"{cls.__name__}: unknown field {unknown[0]!r}")
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})


def check_info(info: CheckpointInfo, source: str) -> CheckpointInfo:
    """``info`` if this lazytamp can read its model; CheckpointError naming ``source`` if the
    encoding differs."""
    if info.encoding_version != ENCODING_VERSION:
        raise CheckpointError(
            f"{source}: encoding version {info.encoding_version}, "
            f"this lazytamp reads {ENCODING_VERSION}"
        )
    if info.node_features != NODE_FEATURES or info.edge_features != EDGE_FEATURES:
        raise CheckpointError(
            f"{source}: trained on node features {list(info.node_features)} and edge features "
            f"{list(info.edge_features)}, this lazytamp encodes {list(NODE_FEATURES)} and "
            f"{list(EDGE_FEATURES)}"
        )
    if not info.operators:
        raise CheckpointError(f"{source}: checkpoint info: the operator vocabulary is empty")
    return info


def _info_of_record(record: Any, source: str) -> CheckpointInfo:
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise CheckpointError(f"{source}: not a lazytamp policy checkpoint (no {FORMAT!r} record)")
    try:
        data = json.loads(record["info"])
    except (KeyError, TypeError, json.JSONDecodeError):
        raise CheckpointError(f"{source}: checkpoint info: missing or not JSON") from None
    if not isinstance(data, dict):
        raise CheckpointError(f"{source}: checkpoint info: not a JSON object")
    return check_info(CheckpointInfo.from_dict(data, source), source)


def save_checkpoint(path: str | Path, model: PolicyNetwork, info: CheckpointInfo) -> Path:
    """Write ``model``'s weights and ``info`` to ``path`` (folders created); the path."""
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {"format": FORMAT, "info": info.to_json(), "state_dict": model.state_dict()}
    torch.save(record, path)
    return path


class _StubUnpickler(pickle.Unpickler):
    """Reads a torch checkpoint's pickle without torch: every torch class is a stub that
    returns None, tensor storages are never loaded, and any other class is refused."""

    def find_class(self, module: str, name: str) -> Any:
        if module == "collections" and name == "OrderedDict":
            return collections.OrderedDict
        if module == "torch" or module.startswith("torch."):
            return _stub
        raise pickle.UnpicklingError(f"class {module}.{name} is not allowed in a checkpoint")

    def persistent_load(self, pid: Any) -> None:
        return None


def _stub(*args: Any, **kwargs: Any) -> None:
    return None


def read_checkpoint_info(path: str | Path) -> CheckpointInfo:
    """The ``CheckpointInfo`` of the checkpoint at ``path`` without loading its weights (nor
    torch); CheckpointError naming the file for a file that is not a usable checkpoint."""
    source = str(path)
    try:
        with zipfile.ZipFile(path) as archive:
            names = [n for n in archive.namelist() if n.endswith("/data.pkl")]
            if len(names) != 1:
                raise CheckpointError(f"{source}: not a torch checkpoint (no data.pkl record)")
            payload = archive.read(names[0])
    except OSError as exc:
        raise CheckpointError(f"{source}: cannot read: {exc.strerror or exc}") from None
    except zipfile.BadZipFile:
        raise CheckpointError(f"{source}: not a torch checkpoint (not a zip archive)") from None
    try:
        record = _StubUnpickler(io.BytesIO(payload)).load()
    except Exception as exc:  # any malformed pickle: the file is not a checkpoint
        raise CheckpointError(f"{source}: not a torch checkpoint ({exc})") from None
    return _info_of_record(record, source)


def load_model(path: str | Path) -> tuple[PolicyNetwork, CheckpointInfo]:
    """The network stored at ``path`` (in eval mode) and its info; CheckpointError naming the
    file when it is no usable checkpoint (no pickled code is run: weights_only)."""
    import torch

    from lazytamp.planner.policy.model import NetworkShape, PolicyNetwork

    source = str(path)
    try:
        record = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"{source}: cannot read: no such file") from None
    except OSError as exc:
        raise CheckpointError(f"{source}: cannot read: {exc.strerror or exc}") from None
    except Exception as exc:  # torch raises RuntimeError / UnpicklingError for a foreign file
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CheckpointError(f"{source}: not a torch checkpoint ({reason})") from None
    info = _info_of_record(record, source)
    shape_fields = {f.name for f in fields(NetworkShape)}
    try:
        shape = NetworkShape(
            **{k: int(v) for k, v in info.hyperparameters.items() if k in shape_fields}
        )
        model = PolicyNetwork(info.operators, shape)
        model.load_state_dict(record.get("state_dict", {}))
    except (TypeError, ValueError, RuntimeError) as exc:
        first = str(exc).splitlines()[0]
        raise CheckpointError(f"{source}: the weights do not fit the network: {first}") from None
    model.eval()
    return model, info


def resolve_model(name_or_path: str | Path | None) -> Path:
    """The checkpoint file of a model name or path: None or "default" -> the packaged
    ``models/default.pt``; a bare name -> that file (``.pt`` optional) in the packaged models
    folder; anything else -> the path.  CheckpointError when the file does not exist."""
    name = DEFAULT_MODEL if name_or_path is None else str(name_or_path)
    candidate = Path(name)
    if candidate.parent == Path(".") and not candidate.exists():
        packaged = MODELS / (name if name.endswith(".pt") else f"{name}.pt")
        if packaged.is_file():
            return packaged
        available = sorted(p.stem for p in MODELS.glob("*.pt"))
        listed = ", ".join(available) if available else "none is packaged"
        raise CheckpointError(
            f"{name}: no such model file, and no packaged model of that name ({listed}); "
            "train one with `lazytamp policy train DATA... --out MODEL.pt`"
        )
    if not candidate.is_file():
        raise CheckpointError(f"{name}: no such model file")
    return candidate
