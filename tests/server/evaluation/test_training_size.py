"""The training-set-size curve's pieces: the nested subset of the training problems, the
dataset folder's index read, the models planned (and refused with a message naming the
problem), the figures with an unsolved run counted as the time limit."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from lazytamp.server.evaluation.runs import RunRow
from lazytamp.server.evaluation.training_size import (
    ALL_FAMILIES,
    PLOT,
    CurveError,
    TrainingProblem,
    TrainingSettings,
    curve_points,
    nested_subset,
    plan_models,
    read_training_problems,
    section_lines,
)


def _problems() -> list[TrainingProblem]:
    out = []
    for family, count in (("a", 7), ("b", 5)):
        for seed in range(count):
            solved = (seed + len(family)) % 3 != 0
            file = f"{family}-{seed}.npz" if solved else None
            out.append(TrainingProblem(family, seed, f"{family}-{seed:04d}", file, seed + 1))
    return out


def test_the_subsets_are_nested_and_the_same_in_any_order() -> None:
    problems = _problems()
    subsets = {n: nested_subset(problems, n) for n in (1, 2, 3, 5)}
    for n, subset in subsets.items():
        assert {p.family for p in subset} == {"a", "b"}
        for family in ("a", "b"):
            seeds = [p.seed for p in subset if p.family == family]
            assert seeds == list(range(n))  # the n of lowest index
    for small, large in ((1, 2), (2, 3), (3, 5)):
        assert set(subsets[small]) < set(subsets[large])
    shuffled = problems[:]
    for k in range(5):
        random.Random(k).shuffle(shuffled)
        assert {n: nested_subset(shuffled, n) for n in subsets} == subsets
    # a family with fewer problems gives all it has
    assert [p.seed for p in nested_subset(problems, 6) if p.family == "b"] == list(range(5))


def _index(folder: Path, entries: list[dict[str, object]]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "index.jsonl").write_text("".join(json.dumps(e) + "\n" for e in entries))
    return folder


def _entry(family: str, seed: int, solved: bool = True, **extra: object) -> dict[str, object]:
    name = f"{family}-train-{seed:04d}"
    return {
        "problem": name,
        "family": family,
        "split": "train",
        "seed": seed,
        "status": "solved" if solved else "deadline",
        "examples": 3 if solved else 0,
        "file": f"{name}.npz" if solved else None,
        **extra,
    }


def test_the_index_is_read_and_the_models_planned(tmp_path: Path) -> None:
    entries = [_entry("a", s, solved=s != 1) for s in (3, 1, 0, 2)] + [_entry("b", 0)]
    entries.append(_entry("b", 1))
    data = _index(tmp_path / "data", entries)
    problems = read_training_problems(data)
    assert {(p.family, p.seed, p.demonstrated) for p in problems} == {
        ("a", 0, True),
        ("a", 1, False),
        ("a", 2, True),
        ("a", 3, True),
        ("b", 0, True),
        ("b", 1, True),
    }
    models = plan_models(data, [2, 1, 2], TrainingSettings(3, 0), tmp_path / "m")
    assert [m.size for m in models] == [1, 2]
    one, two = models
    assert [(p.family, p.seed) for p in two.problems] == [("a", 0), ("a", 1), ("b", 0), ("b", 1)]
    assert len(two.demonstrations) == 3 and two.examples == 9  # a-1 was not solved
    assert two.per_family() == {"a": (2, 1, 3), "b": (2, 2, 6)}
    assert two.path == tmp_path / "m" / "train-2.pt"
    names = tuple(f"{n}-train-{s:04d}.npz" for n, s in (("a", 0), ("b", 0), ("b", 1)))
    assert two.files == names  # relative to the folder: what checkpoints and manifests record
    assert two.paths == tuple(data / n for n in names)
    assert one.record() == {
        "size": 1,
        "datasets": list(one.files),
        "examples": 6,
        "epochs": 3,
        "seed": 0,
        "patience": 10,
    }


def test_bad_training_data_is_refused_naming_the_problem(tmp_path: Path) -> None:
    settings = TrainingSettings(3, 0)

    def refused(folder: Path, sizes: list[int]) -> str:
        with pytest.raises(CurveError) as info:
            plan_models(folder, sizes, settings, tmp_path / "m")
        return str(info.value)

    assert "no such folder" in refused(tmp_path / "nowhere", [1])
    (tmp_path / "bare").mkdir()
    assert "no index.jsonl" in refused(tmp_path / "bare", [1])
    assert "lists no training problem" in refused(_index(tmp_path / "empty", []), [1])
    data = _index(tmp_path / "d1", [_entry("a", 0), _entry("a", 1, solved=False)])
    assert "must be >= 1" in refused(data, [0])
    assert "holds only 2 training problem(s) of family 'a'" in refused(data, [3])
    none_of_b = _index(tmp_path / "d6", [_entry("a", 0), _entry("b", 0, solved=False)])
    message = refused(none_of_b, [1])
    assert "no demonstrations of family 'b'" in message and "--family b" in message
    unsolved = _index(tmp_path / "d2", [_entry("a", 0, solved=False), _entry("a", 1)])
    assert "none of the first 1 training problem(s)" in refused(unsolved, [1])
    test_split = _index(tmp_path / "d3", [_entry("a", 0, split="test")])
    assert "of the test split" in refused(test_split, [1])
    (tmp_path / "d4").mkdir()
    (tmp_path / "d4" / "index.jsonl").write_text('{"problem": "x"\n')
    assert "index.jsonl:1: not an index entry" in refused(tmp_path / "d4", [1])
    no_family = _index(tmp_path / "d5", [{**_entry("a", 0), "family": None}])
    assert "names no family" in refused(no_family, [1])


def _row(family: str, config: str, status: str, seconds: float) -> RunRow:
    return RunRow(
        family, f"{family}-p{seconds}", 3, config, 0, status, seconds, 0, 0, 0, None, 10.0
    )


def test_the_figures_count_an_unsolved_run_as_the_time_limit() -> None:
    rows = [
        _row("a", "beam1@1", "solved", 2.0),
        _row("a", "beam1@1", "deadline", 10.0),
        _row("b", "beam1@1", "error", 0.5),
        _row("a", "beam1@2", "solved", 1.0),
        _row("b", "beam1@2", "solved", 3.0),
        _row("a", "lazy-hadd", "solved", 4.0),
        _row("b", "lazy-hadd", "no_skeleton", 0.1),
    ]
    points = {
        (p.family, p.config, p.size): (p.runs, p.solved, p.percent, p.mean_seconds)
        for p in curve_points(rows, ["beam1"], [2, 1], ["lazy-hadd"], 10.0)
    }
    assert points == {
        ("a", "beam1", 1): (2, 1, 50.0, 6.0),
        ("b", "beam1", 1): (1, 0, 0.0, 10.0),
        ("a", "beam1", 2): (1, 1, 100.0, 1.0),
        ("b", "beam1", 2): (1, 1, 100.0, 3.0),
        ("a", "lazy-hadd", None): (1, 1, 100.0, 4.0),
        ("b", "lazy-hadd", None): (1, 0, 0.0, 10.0),
        (ALL_FAMILIES, "beam1", 1): (3, 1, pytest.approx(100 / 3), 22 / 3),
        (ALL_FAMILIES, "beam1", 2): (2, 2, 100.0, 2.0),
        (ALL_FAMILIES, "lazy-hadd", None): (2, 1, 50.0, 7.0),
    }


def test_the_section_names_the_families_held_out_from_training(tmp_path: Path) -> None:
    data = _index(tmp_path / "data", [_entry("a", 0)])
    (model,) = plan_models(data, [1], TrainingSettings(3, 0), tmp_path / "m")
    rows = [_row("a", "beam1@1", "solved", 2.0), _row("b", "beam1@1", "deadline", 10.0)]
    points = curve_points(rows, ["beam1"], [1], [], 10.0)
    lines = section_lines([model], points, ["beam1"], 10.0, tmp_path)
    assert f"Held out from training (no training problem of them in `{data}`): b." in lines
    assert (tmp_path / PLOT).read_bytes()[:4] == b"\x89PNG"
    only_a = curve_points(rows[:1], ["beam1"], [1], [], 10.0)
    assert not any(
        "Held out" in line for line in section_lines([model], only_a, ["beam1"], 10.0, tmp_path)
    )
