"""``lazytamp policy``: the learned skeleton-search policy (paper, Section "Architecture and
Training of the Skeleton Search Policy").  One sub-command per entry of ``SUBCOMMANDS``, each an
object with ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int`` like a top-level command.

``lazytamp policy dataset`` writes the behaviour-cloning training set: the demonstrations are
the solutions LAZY(h_add) (the default ``LazyConfig``) finds on a family's problems, one
(goal, state, action) example per action of each solution
(``lazytamp.planner.policy.demonstrations``).  With ``--from-db STORE`` every solved run of a
lazytamp store is a demonstration instead: its problem rebuilt from the stored document, the
skeleton and CG from its stored ``skeleton_found`` event (a run whose events were not stored is
skipped with a note).

Output, in ``--out DIR``: one dataset file (``lazytamp.planner.policy.dataset``) per solved
problem, ``<problem name>.npz`` (``run-<id>.npz`` from a store), and ``index.jsonl``, one line
per problem attempted (its name, family, split, seed, status, examples, seconds, file).  A rerun
on the same DIR skips every problem the index lists, solved or not (delete a line to retry that
problem); ``load_datasets([DIR])`` reads the whole set.  Problems are solved one at a time, in
this process.  Exit 2 on bad input (unknown domain / family, a bad store, an --out that is a
file).
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from tqdm import tqdm

from lazytamp.planner.registry import Registry

if TYPE_CHECKING:
    from lazytamp.planner.policy.examples import PolicyExample
    from lazytamp.planner.structs import LazyConfig, PDDLStreamProblem

HELP = (
    "the learned skeleton-search policy: build its training set (dataset), train its network "
    "(train), describe a checkpoint (info)"
)

INDEX = "index.jsonl"


class Subcommand(Protocol):
    HELP: str

    def add_arguments(self, parser: argparse.ArgumentParser) -> None: ...

    def run(self, args: argparse.Namespace) -> int: ...


@dataclass
class _Entry:
    """A sub-command defined by functions of this module."""

    HELP: str
    add: Callable[[argparse.ArgumentParser], None]
    go: Callable[[argparse.Namespace], int]

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        self.add(parser)

    def run(self, args: argparse.Namespace) -> int:
        return int(self.go(args))


SUBCOMMANDS: Registry[Subcommand] = Registry("policy command")
"""``policy`` sub-commands by name; another module registers with ``SUBCOMMANDS.add_path(name,
"package.module:attribute")`` (loaded when the parser is built)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="policy_command", required=True)
    for name in SUBCOMMANDS.names():
        command = SUBCOMMANDS.get(name)
        p = sub.add_parser(name, help=command.HELP, description=command.HELP)
        command.add_arguments(p)
        p.set_defaults(_policy_run=command.run)


def run(args: argparse.Namespace) -> int:
    return int(args._policy_run(args) or 0)


# ---------------------------------------------------------------- policy dataset

DATASET_HELP = (
    "write behaviour-cloning data: the demonstrations LAZY(h_add) finds on a family's problems "
    "(or the solved runs of a store, --from-db)"
)


def dataset_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--domain", default=None, help="installed domain (default: the paper's 7-DoF domain)"
    )
    parser.add_argument("--family", default=None, help="problem family, e.g. random, stacking")
    parser.add_argument("--split", choices=("train", "test"), default="train")
    parser.add_argument("--count", type=int, default=50, help="number of problems (default 50)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first problem (default 0)")
    parser.add_argument(
        "--time-limit", type=float, default=30.0, help="seconds per problem (default 30)"
    )
    parser.add_argument(
        "--from-db", type=Path, default=None, help="a lazytamp store: its solved runs instead"
    )
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


@dataclass
class _Outcome:
    status: str
    examples: list[PolicyExample]
    seconds: float
    actions: int = 0
    message: str = ""


def _check_args(args: argparse.Namespace) -> None:
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} exists and is not a directory")
    if args.from_db is not None:
        if not args.from_db.is_file():
            raise ValueError(f"--from-db {args.from_db}: no such file")
        return
    if args.family is None:
        raise ValueError("--family is required (or --from-db STORE)")
    if args.count < 0:
        raise ValueError(f"--count must be >= 0, got {args.count}")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    if not args.time_limit > 0:
        raise ValueError(f"--time-limit must be > 0, got {args.time_limit}")


def run_dataset(args: argparse.Namespace) -> int:
    try:
        _check_args(args)
        return collect(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def collect(args: argparse.Namespace) -> int:
    """Write the demonstrations ``args`` asks for into ``args.out``, resuming from its index:
    the store's solved runs (``args.from_db``) or the family's generated problems, solved;
    ValueError for input that cannot be used.  The training jobs of the REST API call it too."""
    args.out.mkdir(parents=True, exist_ok=True)
    done = read_index(args.out / INDEX)
    if args.from_db is not None:
        return _from_db(args, done)
    return _from_family(args, done)


def read_index(path: Path) -> dict[str, dict[str, Any]]:
    """The problems an earlier run on ``path`` (a dataset folder's ``index.jsonl``) attempted,
    by name; ValueError naming the line that is not an index entry."""
    done: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return done
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
            done[str(entry["problem"])] = entry
        except (ValueError, KeyError, TypeError):
            raise ValueError(f"{path}:{lineno}: not an index entry: {line[:80]!r}") from None
    return done


def _record(
    out: Path, name: str, outcome: _Outcome, operators: tuple[str, ...], source: dict[str, Any]
) -> dict[str, Any]:
    """Write a solved problem's dataset file, then its index line (so a line means done)."""
    from lazytamp.planner.policy.dataset import Dataset, save_dataset

    file = None
    if outcome.examples:
        source = {**source, "examples": len(outcome.examples), "actions": outcome.actions}
        file = save_dataset(
            out / f"{name}.npz", Dataset(tuple(outcome.examples), operators, (source,))
        ).name
    entry = {
        **source,
        "problem": name,
        "status": outcome.status,
        "examples": len(outcome.examples),
        "seconds": round(outcome.seconds, 3),
        "file": file,
    }
    if outcome.message:
        entry["message"] = outcome.message
    with open(out / INDEX, "a") as f:
        f.write(json.dumps(entry, sort_keys=True) + "\n")
    return entry


def _problems_of(plugin: Any, args: argparse.Namespace) -> Iterator[Any]:
    if args.family not in plugin.families:
        raise ValueError(
            f"unknown family {args.family!r} for domain {plugin.name!r}; known: "
            f"{', '.join(plugin.families) or 'none'}"
        )
    problems: Iterator[Any] = iter(
        plugin.iter_problems(args.family, args.split, args.count, args.seed)
    )
    return problems


def _from_family(args: argparse.Namespace, done: dict[str, dict[str, Any]]) -> int:
    from lazytamp.domains.registry import DEFAULT_DOMAIN, get_domain
    from lazytamp.planner.structs import LazyConfig

    plugin = get_domain(args.domain or DEFAULT_DOMAIN)
    problems = _problems_of(plugin, args)
    config = LazyConfig()
    solved = attempted = 0
    bar = tqdm(
        total=args.count,
        desc=f"{args.family}/{args.split}",
        unit="problem",
        disable=args.quiet,
        file=sys.stderr,
    )
    with bar:
        for doc in problems:
            prior = done.get(doc.name)
            if prior is None:
                outcome, operators = _solve(doc.model_dump(mode="json"), config, args.time_limit)
                source = {
                    "domain": plugin.name,
                    "family": doc.family,
                    "split": doc.split,
                    "seed": doc.seed,
                    "time_limit": args.time_limit,
                    "config": asdict(config),
                }
                prior = _record(args.out, doc.name, outcome, operators, source)
            attempted += 1
            solved += prior.get("status") == "solved" and bool(prior.get("file"))
            bar.set_postfix_str(f"solved {solved}/{attempted}")
            bar.update(1)
    print(f"{args.family}/{args.split}: solved {solved}/{attempted}; demonstrations in {args.out}")
    return 0


def _problem_of(document: dict[str, Any], seed: int) -> tuple[PDDLStreamProblem, float]:
    """The planner's problem for ``document`` (samplers seeded by ``seed``), with the domain's
    state encoder, and when building it started (``time.perf_counter()``)."""
    from lazytamp.domains.solve import load

    started = time.perf_counter()
    checked, plugin = load(document)
    problem = replace(plugin.build(checked, seed=seed), encoder=plugin.encoder(checked))
    return problem, started


def _solve(
    document: dict[str, Any], config: LazyConfig, time_limit: float
) -> tuple[_Outcome, tuple[str, ...]]:
    """LAZY on one problem document in a space of our own (its CG keys name the solution's
    sampled objects), then the demonstration along the solution."""
    from lazytamp.planner.deadline import Interrupted
    from lazytamp.planner.lazy.algorithm import lazy_on_space
    from lazytamp.planner.lazy.skeleton import SkeletonSpace
    from lazytamp.planner.policy.demonstrations import (
        DemonstrationError,
        demonstration_examples,
        operator_vocabulary,
    )

    seed = int(document.get("seed") or 0)
    problem, started = _problem_of(document, seed)
    operators = operator_vocabulary(problem)
    deadline = started + time_limit
    try:
        space = SkeletonSpace(
            problem, heuristic=config.heuristic, should_stop=lambda: time.perf_counter() >= deadline
        )
    except Interrupted:
        return _Outcome("deadline", [], time.perf_counter() - started), operators
    result = lazy_on_space(
        space, problem, config, time_limit=time_limit, seed=seed, started=started
    )
    seconds = time.perf_counter() - started
    if not result.solved or result.plan is None:
        return _Outcome(result.status, [], seconds, message=result.message), operators
    keys = {a: space.object_keys[a] for s in result.plan for a in s.args if a in space.object_keys}
    try:
        examples = demonstration_examples(problem, result.plan, keys)
    except DemonstrationError as exc:
        return _Outcome("demonstration_error", [], seconds, len(result.plan), str(exc)), operators
    return _Outcome("solved", examples, seconds, len(result.plan)), operators


def _from_db(args: argparse.Namespace, done: dict[str, dict[str, Any]]) -> int:
    from lazytamp.db import queries
    from lazytamp.db.connection import BadDatabase, check_database, connect_readonly
    from lazytamp.db.schema import user_version

    try:
        check_database(args.from_db)  # reads only, as the connection below does
        conn = connect_readonly(args.from_db)
        version = user_version(conn)
    except BadDatabase as exc:
        raise ValueError(f"--from-db: not a lazytamp store: {exc}") from None
    except sqlite3.DatabaseError as exc:
        raise ValueError(f"--from-db {args.from_db}: not a lazytamp store ({exc})") from None
    try:
        if version == 0:
            raise ValueError(f"--from-db {args.from_db}: not a lazytamp store (no schema)")
        runs = _solved_runs(conn, queries)
        solved = attempted = 0
        with tqdm(runs, desc="runs", unit="run", disable=args.quiet, file=sys.stderr) as bar:
            for run_row in bar:
                name = f"run-{run_row['id']}"
                prior = done.get(name)
                if prior is None:
                    prior = _record_run(conn, queries, args, name, run_row)
                attempted += 1
                solved += bool(prior.get("file"))
                bar.set_postfix_str(f"demonstrations {solved}/{attempted}")
    finally:
        conn.close()
    print(f"{args.from_db}: {solved}/{attempted} solved runs as demonstrations in {args.out}")
    return 0


def _solved_runs(conn: Any, queries: Any) -> list[dict[str, Any]]:
    runs: list[dict[str, Any]] = []
    while True:
        page, total = queries.list_runs(conn, status="solved", limit=500, offset=len(runs))
        runs.extend(page)
        if not page or len(runs) >= total:
            return runs


def _record_run(
    conn: Any, queries: Any, args: argparse.Namespace, name: str, run_row: dict[str, Any]
) -> dict[str, Any]:
    """One solved run of the store as a demonstration (or an index line saying why not)."""
    from lazytamp.domains.solve import DocumentError
    from lazytamp.planner.lazy.cg import output_key
    from lazytamp.planner.policy.demonstrations import (
        DemonstrationError,
        demonstration_examples,
        operator_vocabulary,
        parse_step,
    )

    problem_row = queries.get_problem(conn, run_row["problem_id"])
    document = problem_row["document"] if problem_row else {}
    source = {
        "store": str(args.from_db),
        "run": run_row["id"],
        "domain": document.get("domain"),
        "family": document.get("family"),
        "split": document.get("split"),
        "seed": document.get("seed"),
        "name": document.get("name"),
    }
    started = time.perf_counter()
    record = _refined_skeleton(conn, queries, int(run_row["id"]))
    if record is None:
        outcome = _Outcome("no_skeleton", [], 0.0, message="no skeleton_found event stored")
        return _record(args.out, name, outcome, (), source)
    try:
        problem, _ = _problem_of(document, int(run_row["seed"]))
        keys = {
            out: output_key(inst["key"], i)
            for inst in record.cg
            for i, out in enumerate(inst.get("outputs") or [])
        }
        steps = [parse_step(a) for a in record.actions]
        examples = demonstration_examples(problem, steps, keys)
        outcome = _Outcome("solved", examples, time.perf_counter() - started, len(steps))
        return _record(args.out, name, outcome, operator_vocabulary(problem), source)
    except (DocumentError, DemonstrationError, ValueError) as exc:
        outcome = _Outcome(
            "demonstration_error", [], time.perf_counter() - started, message=str(exc)
        )
        return _record(args.out, name, outcome, (), source)


def _refined_skeleton(conn: Any, queries: Any, run_id: int) -> Any:
    """The stored record of the skeleton a run refined into its solution; None without one."""
    offset = 0
    while True:
        page, total = queries.tree_skeletons(conn, run_id, limit=200, offset=offset)
        for node in page:
            if node.get("status") == "refined" and node.get("skeleton_id") is not None:
                return queries.skeleton_record(conn, run_id, int(node["skeleton_id"]))
        offset += len(page)
        if not page or offset >= total:
            return None


SUBCOMMANDS.add("dataset", _Entry(DATASET_HELP, dataset_arguments, run_dataset))
# the model's sub-commands (lazytamp.server.commands.policy_model): train, info
SUBCOMMANDS.add_path("train", "lazytamp.server.commands.policy_model:TRAIN")
SUBCOMMANDS.add_path("info", "lazytamp.server.commands.policy_model:INFO")
