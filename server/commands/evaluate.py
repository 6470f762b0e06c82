"""``lazytamp evaluate``: the paper's evaluation (Section "Experimental Results") as a command.

Every (problem, configuration, seed) of the chosen families' split is solved under one time
limit, ``--workers`` runs at a time, by an executor (``--executor``: ``local`` does each run in
its own process on this machine, ``ray`` each as a task on the Ray cluster at ``--address``;
``lazytamp.server.evaluation.executor``).  The problems are
the domain plugin's (``DomainPlugin.iter_problems``: problems ``--problem-seed``,
``--problem-seed + 1``, ... of the split), written to ``OUT/problems/FAMILY/NAME.json`` and
reused from there by name on a rerun.  A configuration is a named one
(``planner.configs.NAMED_CONFIGS``, e.g. ``beam1``; the table calls it by its name) or a
``SolverConfig`` as inline JSON (called by its short hash, ``custom-1a2b3c4d`` or
``beam1-1a2b3c4d`` when it starts from a name).

``OUT`` receives ``results.csv`` (the ledger a rerun resumes from: only the runs without a
row are done, and with ``--redo-errors`` those whose row is an error; see
``lazytamp.server.evaluation.runs``) and ``results.json`` (one row per
run), ``report.md`` with its plots (``lazytamp.server.evaluation.report``), the plans of the
solved runs under ``plans/`` and ``evaluation.json`` (the time limit, split, configurations
and problems, which a rerun must agree with).  Exit codes: 0 done, 2 bad input, 130
interrupted (the rows finished so far are kept and reported).

With ``--training-sizes N... --training-data DATA`` the evaluation also draws the learned
policy's training-set-size curve (the paper's figure of LAZY(beam_1) against the training set
size; ``lazytamp.server.evaluation.training_size``): for each N a model trained on the first N
training problems of each family in DATA, written to ``OUT/models/train-N.pt`` (used again on a
rerun when trained on the same data), and every learned configuration run with it as
``CONFIG@N`` in the same table; ``OUT/training_size.png`` and a section of the report.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shlex
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from lazytamp.domains.registry import DomainPlugin
    from lazytamp.server.evaluation.runs import RunTask
    from lazytamp.server.evaluation.training_size import CurveModel
    from lazytamp.server.models import SolverConfig

HELP = "evaluate configurations on generated problem families (the paper's tables)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--families", nargs="+", required=True, metavar="FAMILY")
    parser.add_argument("--split", choices=("train", "test"), default="test")
    parser.add_argument("--count", type=int, default=100, help="problems per family (default 100)")
    parser.add_argument(
        "--configs",
        nargs="+",
        default=["lazy-hadd"],
        metavar="NAME_OR_JSON",
        help="named configurations (lazy-hadd, beam1, ...) or SolverConfig objects as JSON",
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0], metavar="S")
    parser.add_argument("--time-limit", type=float, default=90.0, metavar="T", help="s per run")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="runs at a time (default 2; with --executor ray the cluster's CPUs)",
    )
    parser.add_argument(
        "--executor",
        default="local",
        help="where runs are done: local (processes on this machine, the default), ray (tasks"
        " on the Ray cluster at --address) or server (runs queued on the lazytamp server at"
        " --address, default $LAZYTAMP_SERVER or http://127.0.0.1:8000)",
    )
    parser.add_argument(
        "--address",
        default=None,
        metavar="HOST:PORT|URL",
        help="--executor ray: the Ray cluster's head (default: the cluster this machine joined);"
        " --executor server: the server's URL",
    )
    parser.add_argument(
        "--domain",
        default=None,
        help="the families' domain (default: the paper's domain, then any that has the family)",
    )
    parser.add_argument(
        "--problem-seed", type=int, default=0, help="generator seed of the first problem"
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR")
    parser.add_argument(
        "--redo-errors",
        action="store_true",
        help="also do again the runs whose row is an error, killed or crashed (e.g. after"
        " training the checkpoint a configuration lacked)",
    )
    parser.add_argument(
        "--training-sizes",
        nargs="+",
        type=int,
        default=None,
        metavar="N",
        help="the training-set-size curve: for each N, a policy trained on the first N training"
        " problems of each family in --training-data, each learned configuration evaluated with"
        " it as CONFIG@N (e.g. 10 25 50 100)",
    )
    parser.add_argument(
        "--training-data",
        type=Path,
        default=None,
        metavar="DATA",
        help="--training-sizes: the folder `lazytamp policy dataset` wrote the demonstrations to",
    )
    parser.add_argument(
        "--training-epochs",
        type=int,
        default=100,
        metavar="E",
        help="--training-sizes: at most E epochs per model (default 100, as policy train)",
    )
    parser.add_argument(
        "--training-seed",
        type=int,
        default=0,
        metavar="S",
        help="--training-sizes: the training's split, shuffling and weights seed (default 0)",
    )
    parser.add_argument(
        "--training-patience",
        type=int,
        default=10,
        metavar="P",
        help="--training-sizes: stop a model's training after P epochs without a better"
        " validation loss (default 10, as policy train; 0: never)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


class BadInput(ValueError):
    pass


@dataclass(frozen=True)
class Configuration:
    name: str  # as the table names it
    solver: SolverConfig
    row: str | None  # the paper's row it reproduces (a named configuration's)
    # as OUT/evaluation.json records it, where that differs: a model inside OUT is named
    # relative to OUT, so the folder resumes wherever it is moved or cloned to
    recorded: SolverConfig | None = None

    @property
    def config_json(self) -> str:
        return self.solver.model_dump_json()

    @property
    def recorded_json(self) -> str:
        return (self.recorded or self.solver).model_dump_json()


def parse_configuration(text: str) -> Configuration:
    """A named configuration or a SolverConfig as JSON; BadInput naming the problem."""
    import pydantic

    from lazytamp.domains.solve import validation_message
    from lazytamp.planner.configs import NAMED_CONFIGS
    from lazytamp.server.models import SolverConfig

    stripped = text.strip()
    if not stripped.startswith("{"):
        if stripped not in NAMED_CONFIGS:
            raise BadInput(
                f"--configs: unknown configuration {text!r}; named: {', '.join(NAMED_CONFIGS)}"
                " (or a SolverConfig as JSON)"
            )
        solver = SolverConfig.model_validate(stripped).model_copy(update={"record_events": False})
        return Configuration(stripped, solver, NAMED_CONFIGS.get(stripped).row)
    try:
        solver = SolverConfig.model_validate_json(stripped)
    except pydantic.ValidationError as exc:
        raise BadInput(f"--configs {text}: {validation_message(exc)}") from None
    if solver.warm_start:
        raise BadInput(f"--configs {text}: warm_start needs a server's store of earlier runs")
    solver = solver.model_copy(update={"record_events": False})
    canonical = json.dumps(json.loads(solver.model_dump_json()), sort_keys=True)
    digest = hashlib.sha1(canonical.encode()).hexdigest()[:8]
    return Configuration(f"{solver.name or 'custom'}-{digest}", solver, None)


def plugin_for(family: str, domain: str | None) -> DomainPlugin[Any]:
    """The plugin generating ``family``: ``domain``'s, else the default domain's, else the first
    installed domain that has it."""
    from lazytamp.domains.registry import DEFAULT_DOMAIN, DOMAINS, get_domain

    names = [domain] if domain else [DEFAULT_DOMAIN, *(n for n in DOMAINS if n != DEFAULT_DOMAIN)]
    known = []
    for name in names:
        try:
            plugin = get_domain(name)
        except ImportError:
            continue
        except ValueError as exc:
            raise BadInput(f"--domain: {exc}") from None
        if family in plugin.families:
            return plugin
        known += [f"{f} ({name})" for f in plugin.families]
    raise BadInput(f"--families: unknown family {family!r}; known: {', '.join(known) or 'none'}")


@dataclass(frozen=True)
class Problem:
    family: str
    name: str
    path: Path
    size: int  # objects in the scene


def _size(plugin: DomainPlugin[Any], data: dict[str, Any]) -> int:
    from lazytamp.domains.registry import ProblemDocument

    summary = plugin.summarize(plugin.check(ProblemDocument.model_validate(data)))
    return sum(summary.objects.values())


def family_problems(
    plugin: DomainPlugin[Any], family: str, args: argparse.Namespace, known: dict[str, Any]
) -> list[Problem]:
    """The family's problems in ``OUT/problems/FAMILY``: those the manifest lists when all
    their files are there, else generated (an existing file of a problem's name is reused)."""
    from tqdm import tqdm

    folder = args.out / "problems" / family
    entry = known.get(family)
    names: list[str] = []
    if (
        entry
        and entry.get("problem_seed") == args.problem_seed
        and entry.get("domain") == plugin.name
    ):
        names = list(entry.get("problems", []))[: args.count]
    if len(names) < args.count or not all((folder / f"{n}.json").is_file() for n in names):
        folder.mkdir(parents=True, exist_ok=True)
        names = []
        try:
            docs = plugin.iter_problems(family, args.split, args.count, args.problem_seed)
            bar = tqdm(
                docs,
                total=args.count,
                desc=f"problems {family}/{args.split}",
                unit="problem",
                disable=args.quiet,
                file=sys.stderr,
            )
            for doc in bar:
                path = folder / f"{doc.name}.json"
                if not path.is_file():
                    path.write_text(doc.model_dump_json(indent=1) + "\n", encoding="utf-8")
                names.append(doc.name)
        except ValueError as exc:
            raise BadInput(f"{family}: {exc}") from None
    known[family] = {"domain": plugin.name, "problem_seed": args.problem_seed, "problems": names}
    problems = []
    for name in names:
        path = folder / f"{name}.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            problems.append(Problem(family, name, path, _size(plugin, data)))
        except json.JSONDecodeError as exc:
            raise BadInput(f"{path}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None
        except ValueError as exc:  # pydantic's ValidationError too
            raise BadInput(f"{path}: {exc}") from None
    return problems


def _manifest(
    args: argparse.Namespace, configs: list[Configuration], models: list[CurveModel]
) -> dict[str, Any]:
    """``OUT/evaluation.json`` as a rerun finds it, checked against this evaluation (its
    configurations, and what the training-set-size curve's models are trained on)."""
    from lazytamp.server.evaluation.training_size import stored_record_differs

    path = args.out / "evaluation.json"
    manifest: dict[str, Any] = {}
    if path.is_file():
        try:
            manifest = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise BadInput(f"{path}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None
    limit = manifest.get("time_limit")
    if limit is not None and float(limit) != args.time_limit:
        raise BadInput(
            f"{args.out} holds an evaluation with --time-limit {limit:g}; give that limit or"
            " another --out"
        )
    split = manifest.get("split")
    if split is not None and split != args.split:
        raise BadInput(f"{args.out} holds an evaluation of the {split} split; use another --out")
    stored = manifest.setdefault("configs", {})
    for c in configs:
        if stored.get(c.name, c.recorded_json) != c.recorded_json:
            raise BadInput(
                f"configuration {c.name!r} differs from the one {args.out} was evaluated with"
                f" ({stored[c.name]}); use another --out"
            )
        stored[c.name] = c.recorded_json
    records = manifest.setdefault("training_sizes", {}) if models else {}
    changed = stored_record_differs(records, models)
    if changed is not None:
        raise BadInput(
            f"{args.out} was evaluated with a model of {changed.size} training problems per"
            f" family trained otherwise ({json.dumps(records[str(changed.size)])}); now"
            f" {json.dumps(changed.record())}: use another --out"
        )
    records.update({str(m.size): m.record() for m in models})
    manifest.update(time_limit=args.time_limit, split=args.split)
    manifest.setdefault("families", {})
    return manifest


@dataclass(frozen=True)
class Curve:
    """The training-set-size curve of an evaluation: its models, the learned configurations
    (by name) run with each, those configurations under each model (``CONFIG@N``) and the
    configurations given (the curve's references)."""

    models: list[CurveModel]
    learned: list[str]
    configs: list[Configuration]
    references: list[str]


def _learned(config: Configuration) -> bool:
    """Whether the configuration's policy is a learned one (it loads a model)."""
    from lazytamp.planner.policy import UniformPolicy

    return config.solver.lazy_config().policy not in (None, UniformPolicy.name)


def _curve(args: argparse.Namespace, configs: list[Configuration], families: list[str]) -> Curve:
    """The curve ``--training-sizes`` asks for (none without it); BadInput naming the problem."""
    from lazytamp.server.evaluation.training_size import (
        CurveError,
        TrainingSettings,
        curve_label,
        plan_models,
    )

    if args.training_sizes is None:
        return Curve([], [], [], [])
    learned = [c for c in configs if _learned(c)]
    if not learned:
        raise BadInput(
            "--training-sizes trains a learned policy: --configs names none (a configuration"
            ' with a learned policy: beam1, beam10, bfs, policy-only, or JSON with "policy":'
            ' "gat")'
        )
    settings = TrainingSettings(args.training_epochs, args.training_seed, args.training_patience)
    try:
        models = plan_models(
            args.training_data, args.training_sizes, settings, args.out.resolve() / "models"
        )
    except CurveError as exc:
        raise BadInput(str(exc)) from None
    held_out = [f for f in families if f not in models[0].per_family()]
    if held_out:
        print(f"held out from training (not in {args.training_data}): {', '.join(held_out)}")
    extra = [
        Configuration(
            curve_label(c.name, m.size),
            c.solver.model_copy(update={"model": str(m.path)}),
            None,
            c.solver.model_copy(update={"model": f"models/{m.path.name}"}),
        )
        for c in learned
        for m in models
    ]
    return Curve(models, [c.name for c in learned], extra, [c.name for c in configs])


def _train_curve(args: argparse.Namespace, curve: Curve) -> None:
    """Train the curve's models that are not in ``OUT/models`` as planned."""
    from lazytamp.server.evaluation.training_size import CurveError, prepare_models

    try:
        prepare_models(curve.models, progress=not args.quiet, say=print)
    except CurveError as exc:
        raise BadInput(str(exc)) from None


def _preload(plugins: list[DomainPlugin[Any]], configs: list[Configuration]) -> list[str]:
    """Modules for the run processes to import once: the domains and the configured policies."""
    from lazytamp.planner.policy import POLICIES

    modules = ["lazytamp.server.models", "lazytamp.planner.lazy.skeleton"]
    modules += [type(p).__module__ for p in plugins]
    for c in configs:
        policy = c.solver.lazy_config().policy
        try:
            modules.append(POLICIES.get(policy or "uniform").__module__)
        except (ValueError, ImportError):
            pass  # each run of it says why
    return list(dict.fromkeys(modules))


def _check_args(args: argparse.Namespace) -> None:
    from lazytamp.server.evaluation.executor import EXECUTORS

    if args.count < 1:
        raise BadInput(f"--count must be >= 1, got {args.count}")
    if not args.time_limit > 0 or args.time_limit == float("inf"):
        raise BadInput(f"--time-limit must be a positive number of seconds, got {args.time_limit}")
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers must be >= 1, got {args.workers}")
    if any(s < 0 for s in args.seeds) or args.problem_seed < 0:
        raise BadInput("seeds must be >= 0")
    if args.executor not in EXECUTORS:
        raise BadInput(
            f"--executor: unknown executor {args.executor!r}; known: {', '.join(EXECUTORS)}"
        )
    if args.address is not None and args.executor == "local":
        raise BadInput(
            "--address names a Ray cluster or a server: give it with --executor ray or server"
        )
    if args.out.exists() and not args.out.is_dir():
        raise BadInput(f"--out {args.out} exists and is not a directory")
    if args.training_sizes is not None:
        if args.training_data is None:
            raise BadInput(
                "--training-sizes needs --training-data DATA (a `lazytamp policy dataset` folder)"
            )
        bad = [n for n in args.training_sizes if n < 1]
        if bad:
            raise BadInput(
                f"--training-sizes must be >= 1 (training problems per family), got {bad[0]}"
            )
        if args.training_epochs < 1:
            raise BadInput(f"--training-epochs must be >= 1, got {args.training_epochs}")
        if args.training_patience < 0:
            raise BadInput(f"--training-patience must be >= 0, got {args.training_patience}")
        if args.training_seed < 0:
            raise BadInput(f"--training-seed must be >= 0, got {args.training_seed}")
    elif args.training_data is not None:
        raise BadInput("--training-data is the training set of --training-sizes: give both")


def _paper(
    configs: list[Configuration], families: dict[str, DomainPlugin[Any]], args: argparse.Namespace
) -> tuple[dict[tuple[str, str], tuple[float, float]], list[str]]:
    """The paper's number per (family, configuration) and what the report says of them."""
    paper: dict[tuple[str, str], tuple[float, float]] = {}
    sources: dict[str, str] = {}
    for family, plugin in families.items():
        ref = plugin.reference
        if ref is None:
            continue
        for c in configs:
            cell = ref.rows.get(c.row or "", {}).get(family)
            if cell is None:
                continue
            paper[(family, c.name)] = cell
            how = (
                f"{ref.problems_per_family} problems per family, {ref.time_limit:g} s,"
                f" {ref.seeds} seeds"
            )
            sources[plugin.name] = f"{plugin.name}: {ref.source} ({how})"
            if ref.time_limit != args.time_limit or ref.problems_per_family != args.count:
                sources[plugin.name] += (
                    f"; this evaluation: {args.count} problems per family, {args.time_limit:g} s,"
                    f" {len(args.seeds)} seed(s), so not comparable as it stands"
                )
    rows = [f"{c.name} = {c.row}" for c in configs if any(k[1] == c.name for k in paper)]
    lines = list(sources.values())
    if rows:
        lines.append("configurations and the paper's rows: " + ", ".join(rows))
    return paper, lines


def _tasks(
    problems: list[Problem], configs: list[Configuration], args: argparse.Namespace
) -> list[RunTask]:
    from lazytamp.server.evaluation.runs import RunTask

    return [
        RunTask(
            p.family,
            p.name,
            p.size,
            c.name,
            c.config_json,
            seed,
            args.time_limit,
            str(p.path),
            str(args.out / "plans" / p.family / f"{p.name}.{c.name}.{seed}.json"),
        )
        for p in problems
        for c in configs
        for seed in args.seeds
    ]


def _execute(
    args: argparse.Namespace, tasks: list[RunTask], ledger: Any, preload: list[str]
) -> bool | None:
    """Do the tasks with the chosen executor, a row appended as each finishes; False when
    interrupted, None when the executor cannot start."""
    from tqdm import tqdm

    from lazytamp.server.evaluation.executor import EXECUTORS

    options: dict[str, Any] = {"preload": preload}
    if args.workers is not None:
        options["workers"] = args.workers
    if args.address is not None:
        options["address"] = args.address
    try:
        executor = EXECUTORS.get(args.executor)(**options)
    except RuntimeError as exc:  # an executor that cannot start (Ray missing or unreachable)
        print(f"lazytamp evaluate: --executor {args.executor}: {exc}", file=sys.stderr)
        return None
    solved: Counter[str] = Counter()
    done: Counter[str] = Counter()
    bar = tqdm(total=len(tasks), unit="run", disable=args.quiet, file=sys.stderr, desc="evaluate")
    try:
        for row in executor.run(tasks):
            ledger.append(row)
            done[row.config] += 1
            solved[row.config] += row.solved
            bar.set_postfix_str(", ".join(f"{c} {solved[c]}/{done[c]} solved" for c in done))
            bar.update()
    except KeyboardInterrupt:
        return False
    finally:
        bar.close()
    return True


def _curve_section(args: argparse.Namespace, curve: Curve, rows: list[Any]) -> list[str]:
    """The report's section on the training-set-size curve (none without one)."""
    from lazytamp.server.evaluation.training_size import curve_points, section_lines

    if not curve.models:
        return []
    sizes = [m.size for m in curve.models]
    points = curve_points(rows, curve.learned, sizes, curve.references, args.time_limit)
    return section_lines(curve.models, points, curve.learned, args.time_limit, args.out)


def _in_order(rows: list[Any], families: list[str], configs: list[str]) -> list[Any]:
    """The rows with the families and configurations in the order given (any others after)."""
    rank = {name: i for i, name in enumerate(families + configs)}
    return sorted(
        rows,
        key=lambda r: (
            rank.get(r.family, len(rank)),
            r.family,
            rank.get(r.config, len(rank)),
            r.config,
        ),
    )


def run(args: argparse.Namespace) -> int:
    from lazytamp.server.evaluation.report import summarize, write_report
    from lazytamp.server.evaluation.runs import Ledger, pending

    started = time.perf_counter()
    try:
        _check_args(args)
        configs = list({c.name: c for c in map(parse_configuration, args.configs)}.values())
        plugins = {f: plugin_for(f, args.domain) for f in dict.fromkeys(args.families)}
        curve = _curve(args, configs, list(plugins))
        configs += curve.configs
        args.out.mkdir(parents=True, exist_ok=True)
        manifest = _manifest(args, configs, curve.models)
        per_family = [
            family_problems(plugin, f, args, manifest["families"]) for f, plugin in plugins.items()
        ]
        # the k-th problem of every family before the (k+1)-th of any: a stopped evaluation's
        # rows cover every family alike
        problems = [
            ps[k]
            for k in range(max(map(len, per_family), default=0))
            for ps in per_family
            if k < len(ps)
        ]
        _train_curve(args, curve)
    except BadInput as exc:
        print(f"lazytamp evaluate: {exc}", file=sys.stderr)
        return 2
    (args.out / "evaluation.json").write_text(json.dumps(manifest, indent=1) + "\n", "utf-8")
    tasks = _tasks(problems, configs, args)
    ledger = Ledger(args.out / "results.csv")
    todo = list(pending(tasks, ledger.rows, args.redo_errors))
    print(f"{len(tasks)} runs: {len(tasks) - len(todo)} done already, {len(todo)} to do")
    preload = _preload(list(plugins.values()), configs)
    finished = _execute(args, todo, ledger, preload) if todo else True
    if finished is None:
        return 2
    rows = _in_order(ledger.finish(), list(plugins), [c.name for c in configs])
    paper, sources = _paper(configs, plugins, args)
    meta = {
        "time_limit": args.time_limit,
        "split": args.split,
        "seeds": sorted({r.seed for r in rows}),
        "configs": manifest["configs"],
        "command": "lazytamp " + shlex.join(sys.argv[1:]) if sys.argv[1:2] == ["evaluate"] else "",
    }
    report = write_report(args.out, rows, paper, meta, sources, _curve_section(args, curve, rows))
    for cell in summarize(rows):
        print(
            f"{cell.family:>14} {cell.config:>16}: {cell.solved}/{cell.runs} solved ({cell.percent:.1f} %)"
        )
    print(f"wrote {args.out / 'results.csv'}, {report} ({time.perf_counter() - started:.1f} s)")
    if not finished:
        print("interrupted: rerun the same command to do the rest", file=sys.stderr)
        return 130
    return 0
