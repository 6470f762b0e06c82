"""A behaviour-cloning training set for the skeleton-search policy (paper, Section
"Architecture and Training of the Skeleton Search Policy", "Training": the (goal, state,
action) tuples along the solutions LAZY(h_add) found on the training problems).

A ``Dataset`` is its ``PolicyExample``s, the operator vocabulary (the domain's action names,
sorted: what the policy's action encoder one-hot encodes) and where the examples came from
(``sources``: one JSON-able dict per demonstration, e.g. the problem's family, split and seed,
or the run it was read from; where each source has an ``"examples"`` count, as those
``lazytamp policy dataset`` writes do, the examples are the sources' in order, so a training
split by problem takes whole sources).

On disk a dataset is one ``.npz`` file (``save_dataset`` / ``load_dataset``; never a pickle):
the examples' arrays concatenated, with offsets into them, and a JSON metadata entry carrying
the format name and version, the graph ``ENCODING_VERSION``, the feature names, the
operators, the sources and the node names of each graph.  Arrays (``n`` examples):

- ``node_offsets`` (n+1), ``nodes`` (sum of nodes, node features): the graphs' node rows;
- ``edge_offsets`` (n+1), ``edges`` (sum of edges, 2; node indices local to the graph),
  ``edge_features`` (sum of edges, edge features);
- ``action_offsets`` (n+1), ``action_operators`` (sum of actions; index into the operators),
  ``argument_offsets`` (sum of actions + 1), ``arguments`` (sum of arguments; node indices);
- ``targets`` (n).

A file that is not such a dataset (unreadable, another format or version, another graph
encoding, inconsistent arrays) raises ``DatasetError`` naming the file and what is wrong.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from lazytamp.planner.policy.examples import ActionChoice, PolicyExample
from lazytamp.planner.policy.graph import (
    EDGE_FEATURES,
    ENCODING_VERSION,
    NODE_FEATURES,
    GraphEncoding,
)

FORMAT = "lazytamp-policy-dataset"
FORMAT_VERSION = 1
SUFFIX = ".npz"

_ARRAYS = (
    "node_offsets",
    "nodes",
    "edge_offsets",
    "edges",
    "edge_features",
    "action_offsets",
    "action_operators",
    "argument_offsets",
    "arguments",
    "targets",
)


class DatasetError(ValueError):
    """A dataset file that cannot be read (the message names the file and the problem)."""


@dataclass(frozen=True)
class Dataset:
    """Behaviour-cloning examples, the operator vocabulary they use and their sources."""

    examples: tuple[PolicyExample, ...]
    operators: tuple[str, ...]
    sources: tuple[dict[str, Any], ...] = ()

    def __post_init__(self) -> None:
        known = set(self.operators)
        for i, ex in enumerate(self.examples):
            for a in ex.actions:
                if a.operator not in known:
                    raise ValueError(
                        f"example {i}: operator {a.operator!r} is not one of the operators "
                        f"{list(self.operators)}"
                    )

    def __len__(self) -> int:
        return len(self.examples)


def merge_datasets(datasets: Iterable[Dataset]) -> Dataset:
    """One dataset of all the examples and sources of ``datasets`` (in order), over the union
    of their operators (sorted)."""
    parts = list(datasets)
    return Dataset(
        tuple(ex for d in parts for ex in d.examples),
        tuple(sorted({op for d in parts for op in d.operators})),
        tuple(s for d in parts for s in d.sources),
    )


def by_source(dataset: Dataset) -> list[tuple[dict[str, Any], tuple[PolicyExample, ...]]]:
    """Each source with its examples (its ``"examples"`` count of them, in order); ValueError
    when the sources do not count the examples exactly."""
    out = []
    i = 0
    for source in dataset.sources:
        n = source.get("examples")
        if not isinstance(n, int) or n < 0:
            raise ValueError(f"source {source} has no example count")
        out.append((source, dataset.examples[i : i + n]))
        i += n
    if i != len(dataset.examples):
        raise ValueError(f"the sources count {i} examples, the dataset has {len(dataset.examples)}")
    return out


def save_dataset(path: str | os.PathLike[str], dataset: Dataset) -> Path:
    """Write ``dataset`` to ``path`` (``.npz``; the suffix is added when missing) atomically (a
    temporary file renamed into place) and return the path written."""
    out = Path(path)
    if out.suffix != SUFFIX:
        out = out.with_name(out.name + SUFFIX)
    arrays = _arrays(dataset)
    meta = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "encoding_version": ENCODING_VERSION,
        "node_features": list(NODE_FEATURES),
        "edge_features": list(EDGE_FEATURES),
        "operators": list(dataset.operators),
        "sources": list(dataset.sources),
        "names": [list(ex.graph.names) for ex in dataset.examples],
        "count": len(dataset.examples),
    }
    blob = np.frombuffer(json.dumps(meta, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        arrays["metadata"] = blob
        np.savez_compressed(f, **arrays)  # type: ignore[arg-type]  # stub: **kwds may be allow_pickle
    os.replace(tmp, out)
    return out


def load_dataset(path: str | os.PathLike[str]) -> Dataset:
    """The dataset in ``path`` (written by ``save_dataset``); ``DatasetError`` naming the file
    and what is wrong when it is not one."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            files = set(z.files)
            missing = [k for k in ("metadata", *_ARRAYS) if k not in files]
            if missing:
                raise DatasetError(f"{p}: not a policy dataset (missing {', '.join(missing)})")
            meta = _metadata(p, z["metadata"])
            arrays = {k: z[k] for k in _ARRAYS}
    except DatasetError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise DatasetError(f"{p}: cannot read a policy dataset ({exc})") from exc
    try:
        return _dataset(meta, arrays)
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise DatasetError(f"{p}: inconsistent policy dataset ({exc})") from exc


def load_datasets(paths: Iterable[str | os.PathLike[str]]) -> Dataset:
    """The datasets in ``paths`` merged (``merge_datasets``); a directory stands for its
    ``*.npz`` files, in name order."""
    files: list[Path] = []
    for path in paths:
        p = Path(path)
        files.extend(sorted(p.glob(f"*{SUFFIX}")) if p.is_dir() else [p])
    return merge_datasets(load_dataset(f) for f in files)


def _metadata(path: Path, blob: npt.NDArray[Any]) -> dict[str, Any]:
    try:
        meta = json.loads(bytes(np.asarray(blob, dtype=np.uint8)).decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: metadata is not JSON ({exc})") from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise DatasetError(f"{path}: not a policy dataset (format is not {FORMAT!r})")
    if meta.get("version") != FORMAT_VERSION:
        raise DatasetError(
            f"{path}: dataset format version {meta.get('version')!r}, this version reads "
            f"{FORMAT_VERSION}"
        )
    if meta.get("encoding_version") != ENCODING_VERSION:
        raise DatasetError(
            f"{path}: graph encoding version {meta.get('encoding_version')!r}, this version "
            f"encodes {ENCODING_VERSION} (regenerate the dataset)"
        )
    for key, expected in (("node_features", NODE_FEATURES), ("edge_features", EDGE_FEATURES)):
        if tuple(meta.get(key, ())) != expected:
            raise DatasetError(f"{path}: {key} {meta.get(key)!r}, expected {list(expected)}")
    for key in ("operators", "sources", "names"):
        if not isinstance(meta.get(key), list):
            raise DatasetError(f"{path}: metadata field {key!r} is missing or not a list")
    return meta


def _arrays(dataset: Dataset) -> dict[str, npt.NDArray[Any]]:
    op_index = {op: i for i, op in enumerate(dataset.operators)}
    exs = dataset.examples
    nf, ef = len(NODE_FEATURES), len(EDGE_FEATURES)
    actions = [a for ex in exs for a in ex.actions]
    return {
        "node_offsets": _offsets(len(ex.graph.names) for ex in exs),
        "nodes": _concat([ex.graph.nodes for ex in exs], (0, nf), np.float32),
        "edge_offsets": _offsets(len(ex.graph.edges) for ex in exs),
        "edges": _concat([ex.graph.edges.reshape(-1, 2) for ex in exs], (0, 2), np.int64),
        "edge_features": _concat([ex.graph.edge_features for ex in exs], (0, ef), np.float32),
        "action_offsets": _offsets(len(ex.actions) for ex in exs),
        "action_operators": np.array([op_index[a.operator] for a in actions], dtype=np.int64),
        "argument_offsets": _offsets(len(a.arguments) for a in actions),
        "arguments": np.array([i for a in actions for i in a.arguments], dtype=np.int64),
        "targets": np.array([ex.target for ex in exs], dtype=np.int64),
    }


def _offsets(counts: Iterable[int]) -> npt.NDArray[np.int64]:
    return np.concatenate([[0], np.cumsum(list(counts), dtype=np.int64)]).astype(np.int64)


def _concat(
    parts: Sequence[npt.NDArray[Any]], empty: tuple[int, int], dtype: type[Any]
) -> npt.NDArray[Any]:
    return np.concatenate(parts).astype(dtype) if parts else np.zeros(empty, dtype=dtype)


def _dataset(meta: Mapping[str, Any], a: Mapping[str, npt.NDArray[Any]]) -> Dataset:
    names: list[list[str]] = meta["names"]
    operators = tuple(str(op) for op in meta["operators"])
    n = len(names)
    for key in ("node_offsets", "edge_offsets", "action_offsets"):
        if a[key].shape != (n + 1,):
            raise ValueError(f"{key} has shape {a[key].shape}, expected ({n + 1},)")
    if a["targets"].shape != (n,):
        raise ValueError(f"targets has shape {a['targets'].shape}, expected ({n},)")
    no, eo, ao, go = (
        a[k] for k in ("node_offsets", "edge_offsets", "action_offsets", "argument_offsets")
    )
    if go.shape != (len(a["action_operators"]) + 1,):
        raise ValueError("argument_offsets does not match action_operators")
    examples = []
    for i in range(n):
        graph = GraphEncoding(
            tuple(names[i]),
            a["nodes"][no[i] : no[i + 1]].astype(np.float32),
            a["edges"][eo[i] : eo[i + 1]].astype(np.int64).reshape(-1, 2),
            a["edge_features"][eo[i] : eo[i + 1]].astype(np.float32),
        )
        if len(graph.nodes) != len(graph.names):
            raise ValueError(f"example {i}: {len(graph.nodes)} node rows for {len(names[i])} names")
        if graph.edges.size and (graph.edges.min() < 0 or graph.edges.max() >= len(graph.names)):
            raise ValueError(f"example {i}: an edge names no node of its graph")
        actions = []
        for j in range(int(ao[i]), int(ao[i + 1])):
            args = tuple(int(x) for x in a["arguments"][go[j] : go[j + 1]])
            if any(not 0 <= x < len(graph.names) for x in args):
                raise ValueError(f"example {i}: an action argument names no node of its graph")
            op = int(a["action_operators"][j])
            if not 0 <= op < len(operators):
                raise ValueError(f"example {i}: operator index {op} is not one of {len(operators)}")
            actions.append(ActionChoice(operators[op], args))
        examples.append(PolicyExample(graph, tuple(actions), int(a["targets"][i])))
    sources = tuple(dict(s) for s in meta["sources"])
    return Dataset(tuple(examples), operators, sources)


__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "Dataset",
    "DatasetError",
    "by_source",
    "load_dataset",
    "load_datasets",
    "merge_datasets",
    "save_dataset",
]
