"""``lazytamp evaluate --training-sizes``: the training-set-size curve end to end on tiny
problems of the 2-D pick-and-place domain (demonstrations -> one model per size -> CONFIG@N rows
in the same results table -> the report's section and plot), resuming (no model trained and no
run done twice; a deleted model trained again, alone) and bad input."""

from __future__ import annotations

import csv
import io
import json
import statistics
from pathlib import Path
from typing import Any

import pytest

from lazytamp.server.cli import main

DOMAIN, FAMILY = "pickplace2d", "growing"
LIMIT = 20.0


def _dataset(data: Path, count: int) -> None:
    argv = ["policy", "dataset", "--domain", DOMAIN, "--family", FAMILY, "--split", "train"]
    argv += ["--count", str(count), "--seed", "0", "--time-limit", "20", "--quiet"]
    assert main([*argv, "--out", str(data)]) == 0


def _evaluate(out: Path, data: Path, *extra: str) -> int:
    return main(
        [
            "evaluate",
            "--domain",
            DOMAIN,
            "--families",
            FAMILY,
            "--count",
            "2",
            "--configs",
            "lazy-hadd",
            "beam1",
            "--seeds",
            "0",
            "--time-limit",
            str(LIMIT),
            "--workers",
            "2",
            "--training-data",
            str(data),
            "--training-epochs",
            "3",
            "--out",
            str(out),
            "--quiet",
            *extra,
        ]
    )


def _rows(out: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO((out / "results.csv").read_text())))


def _section(report: str) -> str:
    start = report.index("## Training-set size")
    return report[start : report.index("\n## ", start + 1)]


def _tables(section: str) -> list[list[list[str]]]:
    """The section's markdown tables, each as its rows of cells (header and rule left out)."""
    tables: list[list[list[str]]] = []
    previous = ""
    for line in section.splitlines():
        if line.startswith("| "):
            if not previous.startswith("|"):
                tables.append([])
            if "---" not in line:
                tables[-1].append([c.strip() for c in line.strip("|").split("|")])
        previous = line
    return [t[1:] for t in tables]


def _expected_curve(rows: list[dict[str, str]]) -> list[list[str]]:
    """The section's figures recomputed from the CSV: beam1@N by N, then the references."""
    wanted = [("beam1@1", "beam1", "1"), ("beam1@2", "beam1", "2")]
    wanted += [("lazy-hadd", "lazy-hadd", "—"), ("beam1", "beam1", "—")]
    out = []
    for family in (FAMILY, "all families"):
        for label, config, size in wanted:
            group = [
                r
                for r in rows
                if r["config"] == label and (family == "all families" or r["family"] == family)
            ]
            solved = [r for r in group if r["status"] == "solved"]
            times = [float(r["planner_seconds"]) if r in solved else LIMIT for r in group]
            out.append(
                [
                    family,
                    config,
                    size,
                    str(len(group)),
                    str(len(solved)),
                    f"{100 * len(solved) / len(group):.1f}",
                    f"{statistics.fmean(times):.2f}",
                ]
            )
    return out


@pytest.mark.slow
def test_the_curve_end_to_end_and_resumed(tmp_path: Path, capsys) -> None:
    data, out = tmp_path / "data", tmp_path / "eval"
    _dataset(data, 2)
    capsys.readouterr()
    assert _evaluate(out, data, "--training-sizes", "1", "2") == 0
    printed = capsys.readouterr().out
    assert "training-set size 1: 1 problems, 1 demonstrations" in printed
    assert "training-set size 2: 2 problems, 2 demonstrations" in printed
    assert "8 runs: 0 done already, 8 to do" in printed
    models = {n: out / "models" / f"train-{n}.pt" for n in (1, 2)}
    assert all(m.is_file() for m in models.values())
    info = [_info(m) for m in models.values()]
    assert [list(i["data"]["datasets"]) for i in info] == [
        ["pickplace2d-growing-train-0-0.npz"],
        [f"pickplace2d-growing-train-0-{k}.npz" for k in (0, 1)],
    ]
    rows = _rows(out)
    assert sorted({r["config"] for r in rows}) == ["beam1", "beam1@1", "beam1@2", "lazy-hadd"]
    assert all(sum(r["config"] == c for r in rows) == 2 for c in ("beam1@1", "beam1@2"))
    assert all(r["status"] != "error" for r in rows), [r["message"] for r in rows]
    manifest = json.loads((out / "evaluation.json").read_text())
    assert json.loads(manifest["configs"]["beam1@2"])["model"] == "models/train-2.pt"
    assert str(tmp_path) not in (out / "evaluation.json").read_text()

    report = (out / "report.md").read_text()
    model_table, figures = _tables(_section(report))
    examples = [str(i["data"]["examples"]) for i in info]
    assert [row[:4] for row in model_table] == [
        ["1", "1", f"1 ({FAMILY} 1/1)", examples[0]],
        ["2", "2", f"2 ({FAMILY} 2/2)", examples[1]],
    ]
    assert figures == _expected_curve(rows)
    assert "counting as the time limit (20 s)" in report
    assert (out / "training_size.png").read_bytes()[:4] == b"\x89PNG"
    assert "(training_size.png)" in report

    # a rerun trains nothing and runs nothing
    stamps = {n: m.stat().st_mtime_ns for n, m in models.items()}
    before = (out / "results.csv").read_text()
    assert _evaluate(out, data, "--training-sizes", "1", "2") == 0
    printed = capsys.readouterr().out
    assert "8 runs: 8 done already, 0 to do" in printed and "training " not in printed
    assert {n: m.stat().st_mtime_ns for n, m in models.items()} == stamps
    assert (out / "results.csv").read_text() == before

    # a deleted model is trained again, alone; its rows stand (same data, same seed: the
    # same weights)
    weights = _weights(models[1])
    models[1].unlink()
    assert _evaluate(out, data, "--training-sizes", "1", "2") == 0
    printed = capsys.readouterr().out
    assert f"training {models[1]}" in printed and f"using {models[2]}" in printed
    assert "8 runs: 8 done already, 0 to do" in printed
    assert models[1].is_file() and models[2].stat().st_mtime_ns == stamps[2]
    again = _weights(models[1])
    assert again.keys() == weights.keys()
    assert all(bool((again[k] == weights[k]).all()) for k in weights)
    assert (out / "results.csv").read_text() == before

    # moved elsewhere with its data (a clone of committed results), it still resumes
    moved, moved_data = tmp_path / "moved" / "eval", tmp_path / "moved" / "data"
    moved.parent.mkdir()
    out.rename(moved)
    data.rename(moved_data)
    assert _evaluate(moved, moved_data, "--training-sizes", "1", "2") == 0
    printed = capsys.readouterr().out
    assert "8 runs: 8 done already, 0 to do" in printed and "training " not in printed
    out, data = moved, moved_data

    # the same folder with other training settings is refused (its rows came from other models)
    assert _evaluate(out, data, "--training-sizes", "1", "--training-seed", "1") == 2
    assert "trained otherwise" in capsys.readouterr().err


def _weights(path: Path) -> dict[str, Any]:
    import torch

    return dict(torch.load(path, weights_only=True)["state_dict"])


def _info(path: Path) -> dict[str, Any]:
    from dataclasses import asdict

    from lazytamp.planner.policy.checkpoint import read_checkpoint_info

    return asdict(read_checkpoint_info(path))


def test_bad_curve_input_exits_2_naming_the_problem(tmp_path: Path, capsys) -> None:
    data, out = tmp_path / "data", tmp_path / "eval"
    data.mkdir()
    (data / "index.jsonl").write_text(
        json.dumps(
            {
                "problem": "p0",
                "family": FAMILY,
                "split": "train",
                "seed": 0,
                "status": "solved",
                "examples": 2,
                "file": "p0.npz",
            }
        )
        + "\n"
    )

    def refused(*argv: str) -> str:
        assert _evaluate(out, data, *argv) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err
        return err

    assert "--training-sizes must be >= 1" in refused("--training-sizes", "2", "0")
    assert "--training-epochs must be >= 1" in refused(
        "--training-sizes", "1", "--training-epochs", "0"
    )
    assert "--training-patience must be >= 0" in refused(
        "--training-sizes", "1", "--training-patience", "-1"
    )
    err = refused("--training-sizes", "1", "--configs", "lazy-hadd", "search-only")
    assert "--training-sizes trains a learned policy: --configs names none" in err
    assert "holds only 1 training problem(s)" in refused("--training-sizes", "2")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "no index.jsonl" in refused("--training-sizes", "1", "--training-data", str(empty))
    other = tmp_path / "other"
    other.mkdir()
    (other / "index.jsonl").write_text(
        json.dumps({"problem": "q", "family": "bottleneck", "split": "train", "seed": 0}) + "\n"
    )
    err = refused("--training-sizes", "1", "--training-data", str(other))
    assert "no demonstrations of family 'bottleneck'" in err
    # --training-sizes without --training-data, and the data without sizes
    argv = ["evaluate", "--domain", DOMAIN, "--families", FAMILY, "--configs", "beam1"]
    argv += ["--out", str(out), "--quiet"]
    assert main([*argv, "--training-sizes", "1"]) == 2
    assert "--training-sizes needs --training-data" in capsys.readouterr().err
    assert main([*argv, "--training-data", str(data)]) == 2
    assert "give both" in capsys.readouterr().err
    assert not (out / "results.csv").exists() and not (out / "models").exists()
