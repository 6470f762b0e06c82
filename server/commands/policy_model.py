"""``lazytamp policy train`` and ``lazytamp policy info``: the learned skeleton-search policy's
model (paper, Section "Architecture and Training of the Skeleton Search Policy").

``lazytamp policy train DATA... --out MODEL.pt`` trains the policy network by behaviour cloning
on the dataset files DATA (``lazytamp policy dataset`` writes them; a directory stands for its
``.npz`` files) and writes the checkpoint MODEL.pt and its loss / top-1 curve MODEL.png
(``lazytamp.planner.policy.training``).  When the datasets' sources count their examples (one
source per solved problem) the validation split takes whole problems.  ``lazytamp policy info
MODEL.pt`` prints what a checkpoint says about itself (without loading torch).  Exit 2 on bad
input (an unreadable dataset or checkpoint, a bad option), the message naming the file.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

TRAIN_HELP = "train the policy network on dataset files (behaviour cloning) into a checkpoint"
INFO_HELP = "print what a policy checkpoint was trained on and how well it did"


def train_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "data", nargs="+", type=Path, help="dataset files (.npz) or folders of them"
    )
    parser.add_argument("--out", type=Path, required=True, help="checkpoint to write (MODEL.pt)")
    parser.add_argument("--epochs", type=int, default=100, help="at most this many (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="split, shuffling and weights seed")
    parser.add_argument("--batch-size", type=int, default=32, help="examples per step (32)")
    parser.add_argument("--lr", type=float, default=1e-4, help="Adam's learning rate (1e-4)")
    parser.add_argument(
        "--validation-fraction",
        type=float,
        default=0.1,
        help="share of the problems (or examples) held out for validation (0.1)",
    )
    parser.add_argument(
        "--patience",
        type=int,
        default=10,
        help="stop after this many epochs without a better validation loss (10; 0: never)",
    )
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run_train(args: argparse.Namespace) -> int:
    from lazytamp.planner.policy.dataset import DatasetError, load_datasets

    try:
        if args.epochs < 1 or args.batch_size < 1 or args.threads < 1:
            raise ValueError("--epochs, --batch-size and --threads must be positive")
        if args.patience < 0:
            raise ValueError(f"--patience must be >= 0, got {args.patience}")
        if args.out.is_dir():
            raise ValueError(f"--out {args.out} is a directory; name the checkpoint file")
        for path in args.data:
            if not path.exists():
                raise ValueError(f"{path}: no such dataset file or folder")
        try:
            data = load_datasets(args.data)
        except DatasetError as exc:
            raise ValueError(str(exc)) from None
        if not data.examples:
            raise ValueError(f"no examples in {', '.join(map(str, args.data))}")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from lazytamp.planner.policy.training import source_groups, train_dataset

    groups = source_groups(data.sources, len(data.examples))
    print(
        f"{len(data.examples)} examples from {len(data.sources)} sources, operators "
        f"{', '.join(data.operators)}; validation split by {'problem' if groups else 'example'}"
    )
    try:
        report = train_dataset(
            data,
            epochs=args.epochs,
            seed=args.seed,
            out_path=args.out,
            batch_size=args.batch_size,
            lr=args.lr,
            validation_fraction=args.validation_fraction,
            patience=args.patience or None,
            progress=not args.quiet,
            datasets=tuple(str(p) for p in args.data),
            threads=args.threads,
        )
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(_summary(report.info))
    print(f"wrote {report.checkpoint} and {report.curve}")
    return 0


def _summary(info: object) -> str:
    from lazytamp.planner.policy.checkpoint import CheckpointInfo

    assert isinstance(info, CheckpointInfo)
    v = info.validation

    def pct(x: float | None) -> str:
        return "-" if x is None else f"{x:.1%}"

    def num(x: float | None) -> str:
        return "-" if x is None else f"{x:.4f}"

    return (
        f"{info.epochs} epochs (kept epoch {v.best_epoch}): validation loss {num(v.loss)}, "
        f"top-1 {pct(v.top1)}; training loss {num(v.training_loss)}, top-1 "
        f"{pct(v.training_top1)} ({info.data.training} training / {info.data.validation} "
        "validation examples)"
    )


def info_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="checkpoint file, or a packaged model's name ('default')")
    parser.add_argument("--json", action="store_true", help="the whole info as JSON")


def run_info(args: argparse.Namespace) -> int:
    from lazytamp.planner.policy.checkpoint import (
        CheckpointError,
        read_checkpoint_info,
        resolve_model,
    )

    try:
        path = resolve_model(args.model)
        info = read_checkpoint_info(path)
    except CheckpointError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(asdict(info), indent=2, sort_keys=True))
        return 0
    print(f"{path}: encoding version {info.encoding_version}, created {info.created}")
    print(f"operators: {', '.join(info.operators)}; seed {info.seed}")
    print(f"data: {info.data.examples} examples from {', '.join(info.data.datasets) or '-'}")
    print(_summary(info))
    return 0


@dataclass(frozen=True)
class PolicySubcommand:
    """A ``lazytamp policy`` sub-command (the shape ``policy.SUBCOMMANDS`` holds)."""

    HELP: str
    add: Callable[[argparse.ArgumentParser], None]
    go: Callable[[argparse.Namespace], int]

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        self.add(parser)

    def run(self, args: argparse.Namespace) -> int:
        return int(self.go(args))


TRAIN = PolicySubcommand(TRAIN_HELP, train_arguments, run_train)
INFO = PolicySubcommand(INFO_HELP, info_arguments, run_info)
