"""Policy checkpoints (lazytamp.planner.policy.checkpoint): round trip, refusals by name."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from lazytamp.planner.policy import checkpoint as ck
from lazytamp.planner.policy.checkpoint import (
    CheckpointError,
    CheckpointInfo,
    DataSummary,
    ValidationFigures,
    load_model,
    read_checkpoint_info,
    resolve_model,
    save_checkpoint,
)
from lazytamp.planner.policy.graph import ENCODING_VERSION
from lazytamp.planner.policy.model import NetworkShape, PolicyNetwork, collate
from tests.planner.policy.synthetic import OPERATORS, examples

ROOT = Path(__file__).resolve().parents[3]


def _info(**changes: object) -> CheckpointInfo:
    info = CheckpointInfo(
        encoding_version=ENCODING_VERSION,
        operators=OPERATORS,
        hyperparameters={**NetworkShape(max_arity=3).as_dict(), "lr": 1e-4},
        data=DataSummary(("a.data",), ({"problem": "p1", "family": "f"},), 20, 18, 2),
        validation=ValidationFigures(0.5, 0.75, 7, 0.4, 0.8),
        epochs=9,
        seed=3,
    )
    return dataclasses.replace(info, **changes)


def _saved(tmp_path: Path, info: CheckpointInfo | None = None) -> tuple[Path, PolicyNetwork]:
    torch.manual_seed(0)
    model = PolicyNetwork(OPERATORS, NetworkShape(max_arity=3))
    return save_checkpoint(tmp_path / "sub" / "model.pt", model, info or _info()), model


def test_a_checkpoint_round_trips(tmp_path: Path) -> None:
    saved = _info()  # one info: its ``created`` stamp is the second it was made
    path, model = _saved(tmp_path, saved)
    info = read_checkpoint_info(path)
    assert info == saved
    loaded, loaded_info = load_model(path)
    assert loaded_info == info and not loaded.training
    assert loaded.operators == OPERATORS and loaded.shape.max_arity == 3
    for name, tensor in model.state_dict().items():
        assert torch.equal(loaded.state_dict()[name], tensor), name
    items = [(e.graph, e.actions) for e in examples(3, seed=0)]
    model.eval()
    with torch.no_grad():
        assert torch.equal(
            loaded(collate(items, OPERATORS, 3)), model(collate(items, OPERATORS, 3))
        )


def test_a_wrong_encoding_version_is_refused_by_name(tmp_path: Path) -> None:
    path, _ = _saved(tmp_path, _info(encoding_version=ENCODING_VERSION - 1))
    expected = (
        f"model.pt: encoding version {ENCODING_VERSION - 1}, this lazytamp reads {ENCODING_VERSION}"
    )
    with pytest.raises(CheckpointError, match=expected):
        read_checkpoint_info(path)
    with pytest.raises(CheckpointError, match=expected):
        load_model(path)
    path, _ = _saved(tmp_path, _info(node_features=("x", "y")))
    with pytest.raises(CheckpointError, match=r"trained on node features \['x', 'y'\]"):
        load_model(path)


def test_files_that_are_no_checkpoint_are_refused_by_name(tmp_path: Path) -> None:
    text = tmp_path / "notes.pt"
    text.write_text("hello")
    for read in (read_checkpoint_info, load_model):
        with pytest.raises(CheckpointError, match=r"notes\.pt: not a torch checkpoint"):
            read(text)
        with pytest.raises(CheckpointError, match=r"missing\.pt: cannot read"):
            read(tmp_path / "missing.pt")
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    for read in (read_checkpoint_info, load_model):
        with pytest.raises(CheckpointError, match="foreign.pt: not a lazytamp policy checkpoint"):
            read(foreign)
    record = {"format": ck.FORMAT, "info": json.dumps({"encoding_version": 1}), "state_dict": {}}
    torch.save(record, tmp_path / "partial.pt")
    with pytest.raises(
        CheckpointError, match="partial.pt: checkpoint info: missing field 'operators'"
    ):
        read_checkpoint_info(tmp_path / "partial.pt")


def test_weights_that_do_not_fit_are_refused(tmp_path: Path) -> None:
    path, _ = _saved(tmp_path, _info(operators=("pick", "place")))  # 4 operators in the weights
    assert read_checkpoint_info(path).operators == ("pick", "place")
    with pytest.raises(CheckpointError, match="model.pt: the weights do not fit the network"):
        load_model(path)


def test_reading_the_info_does_not_import_torch(tmp_path: Path) -> None:
    path, _ = _saved(tmp_path)
    script = (
        "import sys\n"
        "from lazytamp.planner.policy.checkpoint import read_checkpoint_info\n"
        f"info = read_checkpoint_info({str(path)!r})\n"
        "print(info.epochs, 'torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["9", "False"]


def test_resolve_model(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path, _ = _saved(tmp_path)
    assert resolve_model(str(path)) == path
    packaged = tmp_path / "models"
    packaged.mkdir()
    (packaged / "default.pt").write_bytes(path.read_bytes())
    (packaged / "small.pt").write_bytes(path.read_bytes())
    monkeypatch.setattr(ck, "MODELS", packaged)
    monkeypatch.chdir(tmp_path)
    assert resolve_model(None) == resolve_model("default") == packaged / "default.pt"
    assert resolve_model("small") == resolve_model("small.pt") == packaged / "small.pt"
    with pytest.raises(CheckpointError, match=r"big: no such model file.*\(default, small\)"):
        resolve_model("big")
    with pytest.raises(CheckpointError, match=r"nowhere/model\.pt: no such model file"):
        resolve_model("nowhere/model.pt")
    monkeypatch.setattr(ck, "MODELS", tmp_path / "empty")
    with pytest.raises(
        CheckpointError, match=r"default: .*none is packaged.*lazytamp policy train"
    ):
        resolve_model("default")
