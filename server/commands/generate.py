"""``lazytamp generate``: write seeded problems of a family as JSON documents (one file each).

``--domain`` (default rearrangement) picks the installed domain; its plugin's ``generate`` makes
the problems.  For the rearrangement domain problem ``i`` is the problem of seed ``S + i``
(REFERENCE.md "Problem distributions"; ``lazytamp.domains.rearrangement.generators``).  Exit 2 on bad
input (unknown domain / family / split, negative count, an output path that is a file).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable
from pathlib import Path

from tqdm import tqdm

HELP = "generate seeded problems of a family (train or test split) as JSON files"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--domain", default="rearrangement", help="installed domain (default: rearrangement)"
    )
    parser.add_argument(
        "--family", required=True, help="problem family, e.g. random, clutter, stacking"
    )
    parser.add_argument("--split", choices=("train", "test"), default="test")
    parser.add_argument("--count", type=int, default=100, help="number of problems (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first problem (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _problems(domain: str, family: str, split: str, count: int, seed: int) -> Iterable:
    if domain == "rearrangement":
        from lazytamp.domains.rearrangement import generators

        return generators.iter_problems(family, split, count, seed)  # lazily, for the progress bar
    from lazytamp.domains.registry import get_domain

    plugin = get_domain(domain)
    if family not in plugin.families:
        raise ValueError(
            f"unknown family {family!r} for domain {domain!r}; known: {', '.join(plugin.families) or 'none'}"
        )
    return plugin.generate(family, split, count, seed)


def run(args: argparse.Namespace) -> int:
    from lazytamp.domains.registry import DOMAINS

    try:
        if args.domain not in DOMAINS:
            raise ValueError(
                f"unknown domain {args.domain!r}; installed: {', '.join(sorted(DOMAINS))}"
            )
        if args.count < 0:
            raise ValueError(f"--count must be >= 0, got {args.count}")
        if args.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {args.seed}")
        if args.out.exists() and not args.out.is_dir():
            raise ValueError(f"--out {args.out} exists and is not a directory")
        problems = iter(_problems(args.domain, args.family, args.split, args.count, args.seed))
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
