"""The training-set-size curve of a learned policy (paper, Section "Results and Discussion", the
figure "Planning performance of LAZY as a function of training set size" and the paragraph
after it: policies trained on increasing subsets of the training set, each evaluated on the
test set; the percent of test problems solved within the timeout and the average planning time
against the training set size).

The training set is a folder ``lazytamp policy dataset`` wrote: its ``index.jsonl`` lists
every training problem attempted (family, generator seed, status, the ``.npz`` file of its
demonstration when LAZY(h_add) solved it).  The subset of size N (``nested_subset``) is, per
family present there, the N problems of lowest index (generator seed, then name), so the sets
of increasing N are nested and the same on every machine; an unsolved problem of the subset is
counted among its N problems and gives no demonstration.  The model of size N is trained by
``lazytamp policy train``'s function (``planner.policy.training.train_dataset``) on the
demonstrations of its subset and written to ``DIR/models/train-N.pt``; one already there is
used again when its checkpoint records the same dataset files, example count and training
settings (``CurveModel.record``), else it is trained again.

The evaluation then runs each learned configuration with each size's model under the label
``CONFIG@N`` (``curve_label``) in the same results table, so resuming is the table's.  The
curve's figures (``curve_points``) are computed from the table's rows: per family and over all
families, the percent of runs solved and the mean planner time, an unsolved run (any status but
``solved``: out of time, an error) counting as the time limit; the configurations that are not
on the curve are the same figures once, drawn as horizontal reference lines
(``plot_training_size``) and listed in the report's section (``section_lines``).
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ALL_FAMILIES = "all families"
PLOT = "training_size.png"


class CurveError(ValueError):
    """Input the curve cannot be built from; the message names the option or file."""


@dataclass(frozen=True)
class TrainingProblem:
    """One training problem the dataset folder's index lists: its demonstration's ``file``
    (None: not solved, no demonstration) and how many (goal, state, action) examples it has."""

    family: str
    seed: int
    name: str
    file: str | None
    examples: int

    @property
    def demonstrated(self) -> bool:
        return self.file is not None and self.examples > 0


def read_training_problems(folder: Path) -> list[TrainingProblem]:
    """The training problems of the dataset folder ``folder`` (its ``index.jsonl``);
    CurveError for a folder without an index, a line that is no index entry, an entry without
    a family, or problems of the test split."""
    from lazytamp.server.commands.policy import INDEX, read_index

    index = folder / INDEX
    if not folder.is_dir():
        raise CurveError(f"--training-data {folder}: no such folder")
    if not index.is_file():
        raise CurveError(
            f"--training-data {folder}: no {INDEX}; write the demonstrations with `lazytamp"
            f" policy dataset --family F --split train --count N --out {folder}`"
        )
    try:
        entries = read_index(index)
    except ValueError as exc:
        raise CurveError(f"--training-data: {exc}") from None
    problems = []
    for name, entry in entries.items():
        family = entry.get("family")
        if not isinstance(family, str) or not family:
            raise CurveError(f"{index}: the entry of {name!r} names no family")
        if entry.get("split") not in (None, "train"):
            raise CurveError(
                f"{index}: {name!r} is a problem of the {entry.get('split')} split; the curve"
                " trains on training problems only"
            )
        seed = entry.get("seed")
        examples = entry.get("examples")
        file = entry.get("file") if entry.get("status") == "solved" else None
        problems.append(
            TrainingProblem(
                family,
                seed if isinstance(seed, int) else -1,
                name,
                str(file) if file else None,
                examples if isinstance(examples, int) else 0,
            )
        )
    return problems


def nested_subset(problems: Sequence[TrainingProblem], size: int) -> tuple[TrainingProblem, ...]:
    """Per family (in name order), its ``size`` problems of lowest index (generator seed, then
    name): the subset of training-set size ``size``.  A smaller size's subset is part of a
    larger one's, whatever order ``problems`` come in."""
    by_family: dict[str, list[TrainingProblem]] = defaultdict(list)
    for p in problems:
        by_family[p.family].append(p)
    return tuple(
        p
        for family in sorted(by_family)
        for p in sorted(by_family[family], key=lambda p: (p.seed, p.name))[:size]
    )


@dataclass(frozen=True)
class TrainingSettings:
    """How each model of the curve is trained (``train_dataset``'s epochs, seed, patience)."""

    epochs: int = 100
    seed: int = 0
    patience: int = 10


@dataclass(frozen=True)
class CurveModel:
    """The model of training-set size ``size``: trained on the demonstrations of ``problems``
    (the nested subset) from ``folder``, stored at ``path``."""

    size: int
    problems: tuple[TrainingProblem, ...]
    folder: Path
    path: Path
    settings: TrainingSettings

    @property
    def demonstrations(self) -> tuple[TrainingProblem, ...]:
        return tuple(p for p in self.problems if p.demonstrated)

    @property
    def files(self) -> tuple[str, ...]:
        """The demonstrations' dataset files, as named in the folder's index (relative to it:
        what the checkpoint and the manifest record, so that a results folder and its data
        may move to another machine and still resume)."""
        return tuple(str(p.file) for p in self.demonstrations)

    @property
    def paths(self) -> tuple[Path, ...]:
        """The demonstrations' dataset files on this machine (to load them)."""
        return tuple(self.folder / name for name in self.files)

    @property
    def examples(self) -> int:
        return sum(p.examples for p in self.demonstrations)

    def per_family(self) -> dict[str, tuple[int, int, int]]:
        """Family -> (problems, demonstrations, examples) of the subset."""
        out: dict[str, tuple[int, int, int]] = {}
        for p in self.problems:
            n, d, e = out.get(p.family, (0, 0, 0))
            out[p.family] = (n + 1, d + p.demonstrated, e + (p.examples if p.demonstrated else 0))
        return out

    def record(self) -> dict[str, Any]:
        """What the model is trained on and how (the evaluation's manifest keeps it: the rows
        of ``CONFIG@N`` were measured with a model trained so)."""
        return {
            "size": self.size,
            "datasets": list(self.files),
            "examples": self.examples,
            "epochs": self.settings.epochs,
            "seed": self.settings.seed,
            "patience": self.settings.patience,
        }


def plan_models(
    folder: Path, sizes: Sequence[int], settings: TrainingSettings, models_dir: Path
) -> list[CurveModel]:
    """The models of ``sizes`` (ascending, once each) from the dataset folder ``folder``, to be
    stored in ``models_dir``; CurveError for a size below 1, a folder without training
    problems, a family there without a demonstration, a family with fewer training problems
    than a size, or a size whose subset has no demonstration.  A family evaluated but absent
    from the folder is held out from training (as the paper holds out Distractors)."""
    bad = [s for s in sizes if s < 1]
    if bad:
        raise CurveError(
            f"--training-sizes must be >= 1 (training problems per family), got {bad[0]}"
        )
    problems = read_training_problems(folder)
    held: dict[str, list[TrainingProblem]] = defaultdict(list)
    for p in problems:
        held[p.family].append(p)
    if not held:
        raise CurveError(f"--training-data {folder}: its index lists no training problem")
    for family, listed in sorted(held.items()):
        if not any(p.demonstrated for p in listed):
            raise CurveError(
                f"--training-data {folder}: no demonstrations of family {family!r} (its index"
                f" lists {len(listed)} problem(s) of it, none solved); solve more of them with"
                f" `lazytamp policy dataset --family {family} --split train --out {folder}`, or"
                " leave the family out of the folder"
            )
    models = []
    for size in sorted(set(sizes)):
        short = sorted(f for f, ps in held.items() if len(ps) < size)
        if short:
            raise CurveError(
                f"--training-sizes {size}: {folder} holds only {len(held[short[0]])} training"
                f" problem(s) of family {short[0]!r}; collect at least {size} (`lazytamp policy"
                f" dataset --family {short[0]} --split train --count {size} --out {folder}`)"
            )
        model = CurveModel(
            size, nested_subset(problems, size), folder, models_dir / f"train-{size}.pt", settings
        )
        if not model.demonstrations:
            raise CurveError(
                f"--training-sizes {size}: none of the first {size} training problem(s) of each"
                f" family in {folder} was solved: no demonstration to train on"
            )
        models.append(model)
    return models


def trained_as_planned(model: CurveModel) -> bool:
    """Whether ``model.path`` holds a checkpoint trained on the model's data and settings."""
    from lazytamp.planner.policy.checkpoint import CheckpointError, read_checkpoint_info

    if not model.path.is_file():
        return False
    try:
        info = read_checkpoint_info(model.path)
    except CheckpointError:
        return False
    return (
        list(info.data.datasets) == list(model.files)
        and info.data.examples == model.examples
        and info.seed == model.settings.seed
        and info.hyperparameters.get("max_epochs") == model.settings.epochs
        and info.hyperparameters.get("patience") == (model.settings.patience or None)
    )


def train_model(model: CurveModel, progress: bool) -> None:
    """Train the model of ``model``'s size on its subset's demonstrations (``lazytamp policy
    train``'s ``train_dataset``) and write it to ``model.path`` (its loss curve beside it);
    CurveError for a dataset file that does not read."""
    from lazytamp.planner.policy.dataset import DatasetError, load_datasets
    from lazytamp.planner.policy.training import train_dataset

    try:
        data = load_datasets(model.paths)
    except (DatasetError, OSError) as exc:
        raise CurveError(f"--training-data: {exc}") from None
    try:
        train_dataset(
            data,
            epochs=model.settings.epochs,
            seed=model.settings.seed,
            out_path=model.path,
            patience=model.settings.patience or None,
            progress=progress,
            datasets=model.files,
        )
    except ValueError as exc:
        raise CurveError(f"training the model of {model.size} problems per family: {exc}") from None


def prepare_models(
    models: Sequence[CurveModel], progress: bool, say: Callable[[str], None]
) -> list[CurveModel]:
    """Train the models whose checkpoint is missing or was trained otherwise; the ones trained
    (``say`` is told of each model, trained or used again)."""
    trained = []
    for model in models:
        what = (
            f"training-set size {model.size}: {len(model.problems)} problems, "
            f"{len(model.demonstrations)} demonstrations, {model.examples} examples"
        )
        if trained_as_planned(model):
            say(f"{what}: using {model.path}")
            continue
        say(f"{what}: training {model.path}")
        train_model(model, progress)
        trained.append(model)
    return trained


def curve_label(config: str, size: int) -> str:
    """The results table's name of learned configuration ``config`` with the model of ``size``."""
    return f"{config}@{size}"


# -- the curve's figures -------------------------------------------------------------------


@dataclass(frozen=True)
class CurvePoint:
    """The figures of one configuration on one family (or ``ALL_FAMILIES``): ``size`` is the
    training-set size of its model (None: a reference, not on the curve)."""

    family: str
    config: str
    size: int | None
    runs: int
    solved: int
    percent: float
    mean_seconds: float  # an unsolved run counts as the time limit


def _point(
    family: str, config: str, size: int | None, rows: Sequence[Any], limit: float
) -> CurvePoint:
    solved = sum(r.solved for r in rows)
    return CurvePoint(
        family,
        config,
        size,
        runs=len(rows),
        solved=solved,
        percent=100.0 * solved / len(rows),
        mean_seconds=statistics.fmean(
            min(r.planner_seconds, limit) if r.solved else limit for r in rows
        ),
    )


def curve_points(
    rows: Sequence[Any],
    learned: Sequence[str],
    sizes: Sequence[int],
    references: Sequence[str],
    time_limit: float,
) -> list[CurvePoint]:
    """Per family (first-seen order of ``rows``) and then over all families: each learned
    configuration at each size (rows of ``curve_label(config, size)``), then each reference
    configuration; a (family, configuration) without rows is left out."""
    families = list(dict.fromkeys(r.family for r in rows))
    wanted: list[tuple[str, str, int | None]] = [
        (curve_label(c, s), c, s) for c in learned for s in sorted(set(sizes))
    ]
    wanted += [(c, c, None) for c in references]
    groups: dict[tuple[str, str], list[Any]] = defaultdict(list)
    for r in rows:
        groups[(r.family, r.config)].append(r)
        groups[(ALL_FAMILIES, r.config)].append(r)
    return [
        _point(family, config, size, groups[(family, label)], time_limit)
        for family in [*families, ALL_FAMILIES]
        for label, config, size in wanted
        if groups.get((family, label))
    ]


def plot_training_size(points: Sequence[CurvePoint], time_limit: float, out: Path) -> None:
    """Two panels as the paper's figure: percent solved and mean planner time against the
    training-set size, one line per family and learned configuration (all families in black,
    when there are several), the reference configurations over all families as dashed
    horizontal lines."""
    from matplotlib.figure import Figure  # drawn with Agg; pyplot's global state is not used

    fig = Figure(figsize=(10, 4))
    ax_solved, ax_time = fig.subplots(1, 2)
    curves: dict[tuple[str, str], list[CurvePoint]] = defaultdict(list)
    for p in points:
        if p.size is not None:
            curves[(p.family, p.config)].append(p)
    families = list(dict.fromkeys(p.family for p in points if p.family != ALL_FAMILIES))
    colour = {f: f"C{i % 10}" for i, f in enumerate(families)} | {ALL_FAMILIES: "black"}
    several = len({config for _, config in curves}) > 1
    markers = "osD^v<>"
    configs = list(dict.fromkeys(config for _, config in curves))
    for (family, config), line in curves.items():
        if family == ALL_FAMILIES and len(families) == 1:
            continue  # the one family's line
        xs = [p.size for p in line]
        label = f"{family} · {config}" if several else family
        style = {
            "color": colour[family],
            "marker": markers[configs.index(config) % len(markers)],
            "linewidth": 2.5 if family == ALL_FAMILIES else 1.2,
            "label": label,
        }
        ax_solved.plot(xs, [p.percent for p in line], **style)
        ax_time.plot(xs, [p.mean_seconds for p in line], **style)
    references = [p for p in points if p.size is None and p.family == ALL_FAMILIES]
    for i, p in enumerate(references):
        style = {
            "color": f"C{(len(families) + i) % 10}",
            "linestyle": "--",
            "label": f"{p.config} (reference)",
        }
        ax_solved.axhline(p.percent, **style)
        ax_time.axhline(p.mean_seconds, **style)
    sizes = sorted({p.size for p in points if p.size is not None})
    for ax, title, ylabel in (
        (ax_solved, "solved within the time limit", "% solved"),
        (ax_time, "mean planner time", f"mean planner time (s; unsolved = {time_limit:g} s)"),
    ):
        ax.set_xlabel("training problems per family")
        ax.set_xticks(sizes)
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
    ax_solved.set_ylim(-2, 102)
    ax_time.set_ylim(0, time_limit * 1.05)
    ax_solved.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out, dpi=100)


def _model_row(model: CurveModel) -> str:
    from lazytamp.planner.policy.checkpoint import CheckpointError, read_checkpoint_info

    try:
        info = read_checkpoint_info(model.path)
    except CheckpointError:
        return f"| {model.size} | — | — | — | — | — | — | `{model.path.name}` missing |"
    v = info.validation
    per_family = ", ".join(f"{f} {d}/{n}" for f, (n, d, _) in model.per_family().items())
    top1 = "—" if v.top1 is None else f"{100 * v.top1:.1f}"
    return (
        f"| {model.size} | {len(model.problems)} | {len(model.demonstrations)} ({per_family}) |"
        f" {info.data.examples} | {info.data.training} / {info.data.validation} |"
        f" {info.epochs} ({v.best_epoch}) | {top1} | `models/{model.path.name}` |"
    )


def section_lines(
    models: Sequence[CurveModel],
    points: Sequence[CurvePoint],
    learned: Sequence[str],
    time_limit: float,
    out_dir: Path,
) -> list[str]:
    """The report's section on the curve (the models, then the figures as a table) and its
    plot, written to ``out_dir / PLOT``."""
    if points:
        plot_training_size(points, time_limit, out_dir / PLOT)
    settings = models[0].settings if models else TrainingSettings()
    folder = models[0].folder if models else Path()
    trained_on = set(models[0].per_family()) if models else set()
    evaluated = dict.fromkeys(p.family for p in points if p.family != ALL_FAMILIES)
    held_out = [f for f in evaluated if f not in trained_on]
    lines = [
        "## Training-set size",
        "",
        f"The learned configuration(s) {', '.join(learned)} with a policy trained on the first N"
        f" training problems of each family in `{folder}` (the N of lowest generator seed, so"
        " the sets are nested), labelled `CONFIG@N`. Each model is trained as `lazytamp policy"
        f" train` trains (at most {settings.epochs} epochs, patience {settings.patience or 'none'}, seed"
        f" {settings.seed}, the validation split by problem). A training problem that"
        " LAZY(h_add) did not solve counts among the N and gives no demonstration: the"
        " demonstrations and (goal, state, action) examples each model had are these.",
        "",
        *(
            [
                f"Held out from training (no training problem of them in `{folder}`):"
                f" {', '.join(held_out)}.",
                "",
            ]
            if held_out
            else []
        ),
        "| N | training problems | demonstrations (per family, of N) | examples |"
        " training / validation | epochs (kept) | validation top-1 % | model |",
        "|" + "---|" * 8,
        *(_model_row(m) for m in models),
        "",
        "Solved: the percent of runs solved within the time limit. Mean planner time: over all"
        f" runs, an unsolved run (out of time, no skeleton, an error) counting as the time limit"
        f" ({time_limit:g} s). The configurations without N are the references (the"
        " horizontal lines of the plot, over all families); a learned one among them runs the"
        " model its configuration names (a named configuration: the packaged `default`).",
        "",
        "| family | config | N | runs | solved | solved % | mean planner s |",
        "|" + "---|" * 7,
    ]
    lines += [
        f"| {p.family} | {p.config} | {'—' if p.size is None else p.size} | {p.runs} |"
        f" {p.solved} | {p.percent:.1f} | {p.mean_seconds:.2f} |"
        for p in points
    ]
    lines.append("")
    if points:
        lines += [f"![percent solved and mean planner time vs training-set size]({PLOT})", ""]
    return lines


def stored_record_differs(
    stored: Mapping[str, Any], models: Sequence[CurveModel]
) -> CurveModel | None:
    """The first model whose record differs from the one ``stored`` (an evaluation's
    manifest: size -> record) holds for its size; None when all agree or are new."""
    for model in models:
        before = stored.get(str(model.size))
        if before is not None and before != model.record():
            return model
    return None
