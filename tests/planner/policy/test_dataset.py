"""The policy dataset file: a round trip keeps every array and name; bad files are refused
with the file named."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from lazytamp.planner.policy.dataset import (
    Dataset,
    DatasetError,
    by_source,
    load_dataset,
    load_datasets,
    merge_datasets,
    save_dataset,
)
from lazytamp.planner.policy.examples import PolicyExample, action_choice
from lazytamp.planner.policy.graph import GraphObject, encode_graph


def _example(n_blocks: int, target: int, held: bool = False) -> PolicyExample:
    objs = [GraphObject("table", "table", (0.0, 0.0, 0.0), (1.0, 1.0, 0.1))]
    for i in range(n_blocks):
        objs.append(
            GraphObject(f"b{i}", "block", (0.1 * i, 0.2, 0.3), (0.05, 0.05, 0.05), held and i == 0)
        )
    above = {(f"b{i}", "table") for i in range(n_blocks)}
    goal = {("b0", f"b{n_blocks - 1}")} if n_blocks > 1 else set()
    graph = encode_graph(objs, above, goal)
    actions = tuple(
        action_choice(graph, "pick" if i % 2 == 0 else "place", (f"b{i}", "#o3", "table"))
        for i in range(n_blocks)
    )
    return PolicyExample(graph, actions, target)


def _dataset() -> Dataset:
    exs = (_example(3, 2), _example(1, 0, held=True), _example(5, 1))
    return Dataset(exs, ("pick", "place"), ({"family": "f", "seed": 1}, {"run": 7}, {}))


def _same(a: PolicyExample, b: PolicyExample) -> None:
    assert a.graph.names == b.graph.names
    np.testing.assert_array_equal(a.graph.nodes, b.graph.nodes)
    np.testing.assert_array_equal(a.graph.edges, b.graph.edges)
    np.testing.assert_array_equal(a.graph.edge_features, b.graph.edge_features)
    assert a.graph.nodes.dtype == b.graph.nodes.dtype == np.float32
    assert a.graph.edges.dtype == b.graph.edges.dtype == np.int64
    assert a.actions == b.actions
    assert a.target == b.target


def test_round_trip(tmp_path: Path) -> None:
    ds = _dataset()
    path = save_dataset(tmp_path / "train", ds)
    assert path.name == "train.npz"
    back = load_dataset(path)
    assert back.operators == ds.operators
    assert back.sources == ds.sources
    assert len(back) == len(ds) == 3
    for a, b in zip(ds.examples, back.examples, strict=True):
        _same(a, b)
    # arguments that are no graph node (sampled objects) were left out
    assert back.examples[0].actions[1].arguments == (2, 0)


def test_empty_round_trip(tmp_path: Path) -> None:
    back = load_dataset(save_dataset(tmp_path / "e.npz", Dataset((), ("pick",), ())))
    assert back.examples == () and back.operators == ("pick",)


def test_unknown_operator_refused() -> None:
    with pytest.raises(ValueError, match="'pick'"):
        Dataset((_example(2, 0),), ("place",))


def test_merge_and_directory(tmp_path: Path) -> None:
    a = Dataset((_example(2, 1),), ("pick", "place"), ({"i": 0},))
    b = Dataset((_example(1, 0),), ("pick",), ({"i": 1},))
    save_dataset(tmp_path / "b.npz", b)
    save_dataset(tmp_path / "a.npz", a)
    merged = load_datasets([tmp_path])
    assert merged.operators == ("pick", "place")
    assert merged.sources == ({"i": 0}, {"i": 1})
    assert merge_datasets([a, b]).sources == merged.sources


def _rewrite(path: Path, out: Path, **changes: object) -> None:
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(bytes(arrays["metadata"]).decode())
    for k, v in changes.items():
        if k.startswith("array_"):
            arrays[k[len("array_") :]] = np.asarray(v)
        else:
            meta[k] = v
    arrays["metadata"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(out, **arrays)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"version": 99}, "format version 99"),
        ({"format": "other"}, "not a policy dataset"),
        ({"encoding_version": 0}, "graph encoding version 0"),
        ({"names": [["a"]]}, "inconsistent"),
        ({"array_targets": [0, 0, 9]}, "inconsistent"),
        ({"array_action_operators": [5] * 9}, "inconsistent"),
    ],
)
def test_bad_file_named(tmp_path: Path, changes: dict[str, object], message: str) -> None:
    good = save_dataset(tmp_path / "good.npz", _dataset())
    bad = tmp_path / "bad.npz"
    _rewrite(good, bad, **changes)
    with pytest.raises(DatasetError, match=message) as info:
        load_dataset(bad)
    assert str(bad) in str(info.value)


def test_not_a_zip(tmp_path: Path) -> None:
    bad = tmp_path / "x.npz"
    bad.write_text("hello")
    with pytest.raises(DatasetError, match="x.npz"):
        load_dataset(bad)
    with pytest.raises(DatasetError, match="missing.npz"):
        load_dataset(tmp_path / "missing.npz")


def test_missing_array(tmp_path: Path) -> None:
    good = save_dataset(tmp_path / "good.npz", _dataset())
    bad = tmp_path / "bad.npz"
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            if item.filename != "targets.npy":
                zout.writestr(item, zin.read(item.filename))
    with pytest.raises(DatasetError, match="missing targets"):
        load_dataset(bad)


def test_by_source() -> None:
    exs = (_example(2, 0), _example(3, 1), _example(1, 0))
    ds = Dataset(exs, ("pick", "place"), ({"p": "a", "examples": 2}, {"p": "b", "examples": 1}))
    parts = by_source(ds)
    assert [s["p"] for s, _ in parts] == ["a", "b"]
    assert [e for _, es in parts for e in es] == list(exs)
    assert len(parts[0][1]) == 2
    with pytest.raises(ValueError, match="count 2 examples"):
        by_source(Dataset(exs, ("pick", "place"), ({"examples": 2},)))
    with pytest.raises(ValueError, match="no example count"):
        by_source(Dataset(exs, ("pick", "place"), ({},)))
