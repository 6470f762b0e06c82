"""``lazytamp policy train`` and ``lazytamp policy info`` on hand-built dataset files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lazytamp.planner.policy.checkpoint import load_model, read_checkpoint_info
from lazytamp.planner.policy.dataset import Dataset, save_dataset
from lazytamp.server.cli import main
from tests.planner.policy.synthetic import OPERATORS, examples


def _datasets(tmp_path: Path) -> Path:
    folder = tmp_path / "data"
    for k in range(4):  # four problems of 5 examples each
        data = examples(5, seed=k)
        save_dataset(
            folder / f"p{k}", Dataset(tuple(data), OPERATORS, ({"name": f"p{k}", "examples": 5},))
        )
    return folder


def test_train_then_info(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = _datasets(tmp_path)
    out = tmp_path / "models" / "small.pt"
    argv = ["policy", "train", str(folder / "p0.npz"), str(folder), "--out", str(out)]
    assert (
        main([*argv, "--epochs", "2", "--seed", "3", "--validation-fraction", "0.25", "--quiet"])
        == 0
    )
    text = capsys.readouterr().out
    assert "25 examples from 5 sources" in text and "split by problem" in text
    assert f"wrote {out} and {out.with_suffix('.png')}" in text
    info = read_checkpoint_info(out)
    assert info.seed == 3 and info.epochs == 2 and info.data.examples == 25
    # whole problems are held out: 1 of the 5 sources (p0 is given twice: two sources)
    assert info.data.validation == 5 and info.data.training == 20
    assert info.data.datasets == (str(folder / "p0.npz"), str(folder))
    assert [s["name"] for s in info.data.sources] == ["p0", "p0", "p1", "p2", "p3"]
    model, _ = load_model(out)
    assert model.operators == OPERATORS
    assert main(["policy", "info", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"{out}: encoding version" in text and "2 epochs (kept epoch" in text
    assert main(["policy", "info", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["seed"] == 3


def test_bad_input_exits_2_naming_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "m.pt")
    assert main(["policy", "train", str(tmp_path / "none.npz"), "--out", out]) == 2
    assert "none.npz: no such dataset file or folder" in capsys.readouterr().err
    junk = tmp_path / "junk.npz"
    junk.write_text("not a dataset")
    assert main(["policy", "train", str(junk), "--out", out]) == 2
    assert "junk.npz" in capsys.readouterr().err
    folder = _datasets(tmp_path)
    assert main(["policy", "train", str(folder), "--out", out, "--epochs", "0"]) == 2
    assert "--epochs" in capsys.readouterr().err
    assert main(["policy", "train", str(folder), "--out", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert main(["policy", "info", str(junk)]) == 2
    assert "junk.npz: not a torch checkpoint" in capsys.readouterr().err
    assert main(["policy", "info", "no-such-model"]) == 2
    assert "no-such-model: no such model file" in capsys.readouterr().err
