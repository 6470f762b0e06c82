"""Behaviour cloning (lazytamp.planner.policy.training): it fits, it is reproducible, it
records what it saw, and importing the planner does not load torch."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from lazytamp.planner.policy.checkpoint import load_model, read_checkpoint_info
from lazytamp.planner.policy.graph import ENCODING_VERSION
from lazytamp.planner.policy.training import EpochFigures, evaluate, split, train
from tests.planner.policy.synthetic import OPERATORS, examples

ROOT = Path(__file__).resolve().parents[3]


def test_overfitting_twenty_tuples_reaches_full_top1(tmp_path: Path) -> None:
    data = examples(20, seed=0, blocks=(2, 3))  # 2..6 actions each, a random one demonstrated
    report = train(
        data,
        OPERATORS,
        epochs=60,
        seed=0,
        lr=5e-3,
        batch_size=20,
        validation_fraction=0.0,
        patience=None,
        out_path=tmp_path / "fit.pt",
        progress=False,
    )
    model, info = load_model(report.checkpoint)
    loss, top1 = evaluate(model, data)
    assert top1 == 1.0, (loss, report.history[-1])
    assert info.validation.training_top1 == 1.0 and info.validation.loss is None
    assert report.history[0].top1 < 1.0  # it had something to learn


def test_the_same_seed_gives_the_same_weights(tmp_path: Path) -> None:
    data = examples(24, seed=1)
    kwargs = dict(epochs=2, batch_size=8, progress=False)
    seen: list[EpochFigures] = []
    a = train(data, OPERATORS, seed=5, out_path=tmp_path / "a.pt", on_epoch=seen.append, **kwargs)
    b = train(data, OPERATORS, seed=5, out_path=tmp_path / "b.pt", **kwargs)
    c = train(data, OPERATORS, seed=6, out_path=tmp_path / "c.pt", **kwargs)
    wa, wb, wc = (load_model(r.checkpoint)[0].state_dict() for r in (a, b, c))
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert not all(torch.equal(wa[k], wc[k]) for k in wa)
    assert a.history == b.history and tuple(seen) == a.history  # on_epoch saw every epoch


def test_the_checkpoint_records_the_data_and_the_validation_figures(tmp_path: Path) -> None:
    data = examples(30, seed=2)
    report = train(
        data,
        OPERATORS,
        epochs=3,
        seed=0,
        batch_size=16,
        validation_fraction=0.2,
        out_path=tmp_path / "model.pt",
        progress=False,
        datasets=("train.data",),
        sources=({"problem": "p0"},),
    )
    info = read_checkpoint_info(tmp_path / "model.pt")
    assert info == report.info
    assert info.encoding_version == ENCODING_VERSION and info.operators == OPERATORS
    assert (info.data.examples, info.data.training, info.data.validation) == (30, 24, 6)
    assert info.data.datasets == ("train.data",) and info.data.sources == ({"problem": "p0"},)
    best = min(report.history, key=lambda f: f.validation_loss)
    assert info.validation.best_epoch == best.epoch and info.validation.loss == best.validation_loss
    assert info.validation.top1 == best.validation_top1
    assert info.hyperparameters["lr"] == 1e-4 and info.hyperparameters["batch_size"] == 16
    assert info.epochs == 3 and info.seed == 0
    assert report.curve == tmp_path / "model.png"
    assert report.curve.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the kept weights are those of the best epoch
    model, _ = load_model(report.checkpoint)
    val = [data[i] for i in split(30, 0.2, 0)[1]]
    assert evaluate(model, val)[0] == pytest.approx(best.validation_loss, abs=1e-5)


def test_early_stopping_ends_after_patience_epochs_without_improvement(tmp_path: Path) -> None:
    data = examples(20, seed=3)
    # lr 0.5 diverges: the validation loss stops improving within a few epochs
    report = train(
        data,
        OPERATORS,
        epochs=60,
        seed=0,
        lr=0.5,
        validation_fraction=0.25,
        patience=2,
        out_path=tmp_path / "m.pt",
        progress=False,
    )
    assert report.stopped_early and len(report.history) < 60
    assert len(report.history) == report.info.validation.best_epoch + 2


def test_bad_training_input_is_refused(tmp_path: Path) -> None:
    data = examples(4, seed=0)
    with pytest.raises(ValueError, match="no training examples"):
        train([], OPERATORS, epochs=1, seed=0, out_path=tmp_path / "m.pt")
    with pytest.raises(ValueError, match="example 0: operator 'pick' is not in the operators"):
        train(data, ("stack",), epochs=1, seed=0, out_path=tmp_path / "m.pt")
    with pytest.raises(ValueError, match=r"validation fraction must be in \[0, 1\)"):
        train(data, OPERATORS, epochs=1, seed=0, validation_fraction=1.0, out_path=tmp_path / "m")


def test_importing_the_planner_does_not_import_torch() -> None:
    script = (
        "import sys\n"
        "import lazytamp.planner, lazytamp.planner.policy, lazytamp.planner.lazy.priority\n"
        "import lazytamp.planner.policy.checkpoint, lazytamp.planner.policy.examples\n"
        "print(sorted(m for m in ('torch', 'torch_geometric') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_the_split_keeps_groups_whole_and_is_seeded() -> None:
    groups = [0, 0, 0, 1, 1, 2, 2, 2, 2, 3]
    training, validation = split(10, 0.5, 7, groups)
    assert sorted(training + validation) == list(range(10))
    held = {groups[i] for i in validation}
    assert len(held) == 2 and not held & {groups[i] for i in training}
    assert split(10, 0.5, 7, groups) == (training, validation)
    assert len({tuple(split(10, 0.5, s, groups)[1]) for s in range(10)}) > 1
    assert len(split(3, 0.9, 0)[1]) == 2  # at least one example stays for training
    with pytest.raises(ValueError, match="2 group ids for 3 examples"):
        split(3, 0.5, 0, [0, 1])
