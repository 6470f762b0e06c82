"""Behaviour cloning of the skeleton-search policy (paper, Section "Architecture and Training of
the Skeleton Search Policy", "Training and Data Collection"): minimise the cross-entropy between
the policy's distribution over each example's applicable actions and the demonstrated action.

``train`` splits the examples (seeded) into a training and a validation part, runs Adam (by
default lr 1e-4 and batches of 32 (goal, state, action) tuples) for up to ``epochs`` epochs,
stops early once the validation loss has not improved for ``patience`` epochs and keeps the
weights of the best epoch.  It writes the checkpoint (``lazytamp.planner.policy.checkpoint``,
with the data it saw and its validation figures) and, beside it, a plot of the loss and top-1
accuracy per epoch (``MODEL.png`` for ``MODEL.pt``).  ``train_dataset`` trains on a whole
``Dataset``, the validation split taking whole problems when its sources count their examples
(``lazytamp policy train``, the REST API's training jobs and the evaluation's training-set-size
curve train so).  On the CPU a seed gives the same weights run after run (seeded split,
shuffling and initialisation; deterministic algorithms).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from lazytamp.planner.policy.checkpoint import (
    CheckpointInfo,
    DataSummary,
    ValidationFigures,
    save_checkpoint,
)
from lazytamp.planner.policy.dataset import Dataset
from lazytamp.planner.policy.examples import PolicyExample
from lazytamp.planner.policy.graph import ENCODING_VERSION
from lazytamp.planner.policy.model import NetworkShape, PolicyNetwork, best_actions, collate


@dataclass(frozen=True)
class EpochFigures:
    """Mean cross-entropy and top-1 accuracy of one epoch (validation: None without a split)."""

    epoch: int
    loss: float
    top1: float
    validation_loss: float | None
    validation_top1: float | None


@dataclass(frozen=True)
class TrainingReport:
    """What ``train`` wrote and measured."""

    checkpoint: Path
    curve: Path | None
    info: CheckpointInfo
    history: tuple[EpochFigures, ...]
    stopped_early: bool


def _check(examples: Sequence[PolicyExample], operators: Sequence[str]) -> int:
    """The largest number of object arguments of an example's action; ValueError for no
    examples or an operator missing from ``operators``."""
    if not examples:
        raise ValueError("no training examples")
    known = set(operators)
    arity = 1
    for k, example in enumerate(examples):
        for action in example.actions:
            if action.operator not in known:
                raise ValueError(
                    f"example {k}: operator {action.operator!r} is not in the operators "
                    f"({', '.join(operators)})"
                )
            arity = max(arity, len(action.arguments))
    return arity


def split(
    n: int, fraction: float, seed: int, groups: Sequence[int] | None = None
) -> tuple[list[int], list[int]]:
    """A seeded split of ``range(n)`` into (training, validation) indices.  With ``groups``
    (a group id per index, e.g. the problem each example comes from) whole groups go to one
    side; the validation side takes ``round(groups * fraction)`` of them (of the indices
    without), leaving at least one for training."""
    if not 0.0 <= fraction < 1.0:
        raise ValueError(f"validation fraction must be in [0, 1), not {fraction}")
    if groups is None:
        groups = list(range(n))
    elif len(groups) != n:
        raise ValueError(f"{len(groups)} group ids for {n} examples")
    ids = sorted(set(groups))
    order = np.random.default_rng(seed).permutation(len(ids)).tolist()
    size = min(round(len(ids) * fraction), len(ids) - 1)
    held_out = {ids[k] for k in order[:size]}
    training = [i for i in range(n) if groups[i] not in held_out]
    return training, [i for i in range(n) if groups[i] in held_out]


def _batch_loss(
    model: PolicyNetwork, examples: Sequence[PolicyExample]
) -> tuple[torch.Tensor, int]:
    """The mean cross-entropy over ``examples`` (a tensor) and how many the model ranks first."""
    batch = collate(
        [(e.graph, e.actions) for e in examples], model.operators, model.shape.max_arity
    )
    log_p = model(batch)
    starts = np.cumsum([0] + [len(e.actions) for e in examples[:-1]])
    targets = torch.tensor([int(s) + e.target for s, e in zip(starts, examples, strict=True)])
    loss = -log_p[targets].mean()
    best = best_actions(log_p.detach(), batch.action_graph, batch.num_graphs)
    hits = int((best == torch.tensor([e.target for e in examples])).sum())
    return loss, hits


def evaluate(
    model: PolicyNetwork, examples: Sequence[PolicyExample], batch_size: int = 256
) -> tuple[float, float]:
    """Mean cross-entropy and top-1 accuracy of ``model`` on ``examples``."""
    was_training = model.training
    model.eval()
    total, hits = 0.0, 0
    with torch.no_grad():
        for i in range(0, len(examples), batch_size):
            part = examples[i : i + batch_size]
            loss, h = _batch_loss(model, part)
            total += float(loss) * len(part)
            hits += h
    model.train(was_training)
    return total / len(examples), hits / len(examples)


def train(
    examples: Sequence[PolicyExample],
    operators: Sequence[str],
    *,
    epochs: int,
    seed: int,
    out_path: str | Path,
    batch_size: int = 32,
    lr: float = 1e-4,
    validation_fraction: float = 0.1,
    patience: int | None = 10,
    progress: bool = True,
    datasets: Sequence[str] = (),
    sources: Sequence[dict[str, Any]] = (),
    shape: NetworkShape | None = None,
    threads: int | None = 1,
    groups: Sequence[int] | None = None,
    on_epoch: Callable[[EpochFigures], None] | None = None,
) -> TrainingReport:
    """Train a ``PolicyNetwork`` over ``operators`` on ``examples`` and save it at ``out_path``
    (see the module docstring); ``patience`` None never stops early; ``datasets`` and
    ``sources`` are recorded in the checkpoint as the data it saw; ``threads`` is torch's
    thread count while training (None: torch's default; one is fastest on a shared machine);
    ``groups`` (a group id per example, e.g. its problem) keeps each group on one side of the
    validation split; ``on_epoch`` is called with each epoch's figures (progress reports)."""
    if epochs < 1 or batch_size < 1:
        raise ValueError(f"epochs ({epochs}) and batch size ({batch_size}) must be positive")
    arity = _check(examples, operators)
    if shape is None:
        shape = NetworkShape(max_arity=max(2, arity))
    elif shape.max_arity < arity:
        raise ValueError(f"an example has {arity} object arguments; max_arity is {shape.max_arity}")
    training, validation = split(len(examples), validation_fraction, seed, groups)
    train_set = [examples[i] for i in training]
    val_set = [examples[i] for i in validation]
    deterministic = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    previous_threads = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        torch.manual_seed(seed)
        model = PolicyNetwork(tuple(operators), shape)
        history, best_epoch, best_state = _fit(
            model, train_set, val_set, epochs, seed, batch_size, lr, patience, progress, on_epoch
        )
    finally:
        torch.use_deterministic_algorithms(deterministic)
        torch.set_num_threads(previous_threads)
    model.load_state_dict(best_state)
    model.eval()
    best = history[best_epoch - 1]
    info = CheckpointInfo(
        encoding_version=ENCODING_VERSION,
        operators=tuple(operators),
        hyperparameters={
            **shape.as_dict(),
            "lr": lr,
            "batch_size": batch_size,
            "validation_fraction": validation_fraction,
            "patience": patience,
            "max_epochs": epochs,
            "split": "by example" if groups is None else "by group",
        },
        data=DataSummary(
            datasets=tuple(datasets),
            sources=tuple(sources),
            examples=len(examples),
            training=len(train_set),
            validation=len(val_set),
        ),
        validation=ValidationFigures(
            loss=best.validation_loss,
            top1=best.validation_top1,
            best_epoch=best_epoch,
            training_loss=best.loss,
            training_top1=best.top1,
        ),
        epochs=len(history),
        seed=seed,
    )
    checkpoint = save_checkpoint(out_path, model, info)
    curve = plot_curve(history, best_epoch, checkpoint.with_suffix(".png"))
    return TrainingReport(checkpoint, curve, info, tuple(history), len(history) < epochs)


def source_groups(sources: Sequence[dict[str, Any]], count: int) -> list[int] | None:
    """The source index of each of ``count`` examples when the sources count their examples
    exactly (one source per solved problem, as ``lazytamp policy dataset`` writes them), so a
    validation split can take whole problems; None otherwise."""
    counts: list[int] = []
    for source in sources:
        c = source.get("examples")
        if not isinstance(c, int) or isinstance(c, bool) or c < 0:
            return None
        counts.append(c)
    groups = [g for g, c in enumerate(counts) for _ in range(c)]
    return groups if len(groups) == count else None


def train_dataset(
    data: Dataset,
    *,
    epochs: int,
    seed: int,
    out_path: str | Path,
    datasets: Sequence[str] = (),
    **options: Any,
) -> TrainingReport:
    """``train`` on a whole ``Dataset`` (its examples, operators and sources), the validation
    split by problem when its sources count the examples (``source_groups``), else by example;
    ``options`` are ``train``'s keyword arguments.  What ``lazytamp policy train`` and a REST
    training job run."""
    return train(
        data.examples,
        data.operators,
        epochs=epochs,
        seed=seed,
        out_path=out_path,
        datasets=datasets,
        sources=data.sources,
        groups=source_groups(data.sources, len(data.examples)),
        **options,
    )


def _fit(
    model: PolicyNetwork,
    train_set: list[PolicyExample],
    val_set: list[PolicyExample],
    epochs: int,
    seed: int,
    batch_size: int,
    lr: float,
    patience: int | None,
    progress: bool,
    on_epoch: Callable[[EpochFigures], None] | None = None,
) -> tuple[list[EpochFigures], int, dict[str, torch.Tensor]]:
    """The epochs of ``train``: the figures per epoch, the best epoch (1-based, by validation
    loss, or by training loss without a validation split) and that epoch's weights."""
    optimiser = torch.optim.Adam(model.parameters(), lr=lr)
    rng = np.random.default_rng(seed + 1)
    history: list[EpochFigures] = []
    best_loss, best_epoch = math.inf, 0
    best_state = copy.deepcopy(model.state_dict())
    bar = tqdm(range(1, epochs + 1), desc="training", unit="epoch", disable=not progress)
    for epoch in bar:
        model.train()
        total, hits = 0.0, 0
        order = rng.permutation(len(train_set))
        for i in range(0, len(order), batch_size):
            part = [train_set[j] for j in order[i : i + batch_size]]
            optimiser.zero_grad()
            loss, h = _batch_loss(model, part)
            loss.backward()  # type: ignore[no-untyped-call]  # torch's backward is untyped
            optimiser.step()
            total += float(loss.detach()) * len(part)
            hits += h
        val_loss, val_top1 = evaluate(model, val_set) if val_set else (None, None)
        figures = EpochFigures(
            epoch, total / len(train_set), hits / len(train_set), val_loss, val_top1
        )
        history.append(figures)
        watched = figures.loss if val_loss is None else val_loss
        if watched < best_loss:
            best_loss, best_epoch = watched, epoch
            best_state = copy.deepcopy(model.state_dict())
        bar.set_postfix(_postfix(figures))
        if on_epoch is not None:
            on_epoch(figures)
        if patience is not None and epoch - best_epoch >= patience:
            break
    bar.close()
    return history, best_epoch, best_state


def _postfix(f: EpochFigures) -> dict[str, str]:
    out = {"loss": f"{f.loss:.3f}", "top1": f"{f.top1:.1%}"}
    if f.validation_loss is not None and f.validation_top1 is not None:
        out |= {"val_loss": f"{f.validation_loss:.3f}", "val_top1": f"{f.validation_top1:.1%}"}
    return out


def plot_curve(history: Sequence[EpochFigures], best_epoch: int, path: Path) -> Path:
    """The loss and top-1 accuracy per epoch (training and validation) as a PNG at ``path``."""
    from matplotlib.figure import Figure  # drawn with Agg; pyplot's global state is not used

    epochs = [f.epoch for f in history]
    fig = Figure(figsize=(9, 3.5))
    ax_loss, ax_top1 = fig.subplots(1, 2)
    ax_loss.plot(epochs, [f.loss for f in history], label="training")
    ax_top1.plot(epochs, [f.top1 for f in history], label="training")
    if history and history[0].validation_loss is not None:
        ax_loss.plot(epochs, [f.validation_loss for f in history], label="validation")
        ax_top1.plot(epochs, [f.validation_top1 for f in history], label="validation")
    for ax, title in ((ax_loss, "cross-entropy"), (ax_top1, "top-1 accuracy")):
        ax.axvline(best_epoch, color="grey", linestyle=":", label=f"kept (epoch {best_epoch})")
        ax.set_xlabel("epoch")
        ax.set_title(title)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path
