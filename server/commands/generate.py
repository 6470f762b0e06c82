"""``lazytamp generate``: write seeded problems of a family as JSON documents (one file each).

``--domain`` (default: the registry's ``DEFAULT_DOMAIN``, the paper's domain) picks the installed
domain; its plugin makes the problems one at a time (``DomainPlugin.iter_problems``), each a
function of (family, split, seed) only.  Exit 2 on bad input (unknown domain / family / split,
negative count, an output path that is a file).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tqdm import tqdm

if TYPE_CHECKING:
    from lazytamp.domains.registry import DomainPlugin, ProblemDocument

HELP = "generate seeded problems of a family (train or test split) as JSON files"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--domain", default=None, help="installed domain (default: the paper's 7-DoF domain)"
    )
    parser.add_argument(
        "--family", required=True, help="problem family, e.g. random, clutter, stacking"
    )
    parser.add_argument("--split", choices=("train", "test"), default="test")
    parser.add_argument("--count", type=int, default=100, help="number of problems (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first problem (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _problems(
    plugin: DomainPlugin[Any], family: str, split: str, count: int, seed: int
) -> Iterator[ProblemDocument]:
    if family not in plugin.families:
        raise ValueError(
            f"unknown family {family!r} for domain {plugin.name!r}; known: {', '.join(plugin.families) or 'none'}"
        )
    return plugin.iter_problems(family, split, count, seed)  # lazily, for the progress bar


def run(args: argparse.Namespace) -> int:
    from lazytamp.domains.registry import DEFAULT_DOMAIN, get_domain

    try:
        plugin = get_domain(args.domain or DEFAULT_DOMAIN)
        if args.count < 0:
            raise ValueError(f"--count must be >= 0, got {args.count}")
        if args.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {args.seed}")
        if args.out.exists() and not args.out.is_dir():
            raise ValueError(f"--out {args.out} exists and is not a directory")
        problems = _problems(plugin, args.family, args.split, args.count, args.seed)
        args.out.mkdir(parents=True, exist_ok=True)
        written = 0
        for doc in tqdm(
            problems,
            total=args.count,
            desc=f"{args.family}/{args.split}",
            unit="problem",
            disable=args.quiet,
            file=sys.stderr,
        ):
            (args.out / f"{doc.name}.json").write_text(doc.model_dump_json(indent=1) + "\n")
            written += 1
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {written} problems to {args.out}")
    return 0
