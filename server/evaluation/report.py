"""The evaluation's report: percent solved per family and configuration, beside the paper's.

Paper, Section "Results and Discussion": the tables report the percentage of test problems
solved within the timeout, mean and standard deviation across seeds; the figure beside them
plots the solve rate as a function of planning time.  ``summarize`` computes the same from
the results table: per (family, configuration) the percent of its runs solved, the standard
deviation over seeds of each seed's percent (sample deviation; none with one seed), the
median and 90th percentile of the solved runs' planner times, and the errors.
``write_report`` writes ``report.md`` with that table (the paper's number beside each
configuration that reproduces a row of a table the domain carries: ``ReferenceTable``), the
replay validation's tally, the errors, and the plots: the solve rate against time per family
(one curve per configuration: the fraction of runs whose planner time is at most t) and the
planner time against problem size.
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lazytamp.server.evaluation.runs import FAILURES, RunRow

Paper = Mapping[tuple[str, str], tuple[float, float]]  # (family, configuration) -> mean, std


@dataclass(frozen=True)
class Cell:
    """The results of one configuration on one family."""

    family: str
    config: str
    runs: int
    solved: int
    percent: float
    spread: float | None  # standard deviation over seeds of the per-seed percent
    median_seconds: float | None  # of the solved runs' planner times
    p90_seconds: float | None
    errors: int  # rows with status error, killed or crashed


def percent_of(rows: Sequence[RunRow]) -> float:
    return 100.0 * sum(r.solved for r in rows) / len(rows) if rows else 0.0


def seed_spread(rows: Sequence[RunRow]) -> float | None:
    """The sample standard deviation of the per-seed percent solved (None: one seed)."""
    by_seed: dict[int, list[RunRow]] = defaultdict(list)
    for r in rows:
        by_seed[r.seed].append(r)
    if len(by_seed) < 2:
        return None
    return statistics.stdev(percent_of(v) for v in by_seed.values())


def solved_times(rows: Sequence[RunRow]) -> list[float]:
    return sorted(r.planner_seconds for r in rows if r.solved)


def summarize(rows: Sequence[RunRow]) -> list[Cell]:
    """One cell per (family, configuration), families and configurations in first-seen order."""
    groups: dict[tuple[str, str], list[RunRow]] = defaultdict(list)
    for r in rows:
        groups[(r.family, r.config)].append(r)
    families = list(dict.fromkeys(r.family for r in rows))
    configs = list(dict.fromkeys(r.config for r in rows))
    cells = []
    for family in families:
        for config in configs:
            group = groups.get((family, config))
            if not group:
                continue
            times = solved_times(group)
            cells.append(
                Cell(
                    family,
                    config,
                    runs=len(group),
                    solved=sum(r.solved for r in group),
                    percent=percent_of(group),
                    spread=seed_spread(group),
                    median_seconds=statistics.median(times) if times else None,
                    p90_seconds=float(np.percentile(times, 90)) if times else None,
                    errors=sum(r.status in FAILURES for r in group),
                )
            )
    return cells


def _num(value: float | None, digits: int = 1) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


TABLE_HEADER = (
    "| family | config | runs | solved | solved % | ± (seeds) | paper % | median s | p90 s"
    " | errors |"
)


def table_lines(cells: Sequence[Cell], paper: Paper) -> list[str]:
    """The report's results table (markdown)."""
    lines = [TABLE_HEADER, "|" + "---|" * 10]
    for c in cells:
        ref = paper.get((c.family, c.config))
        ref_text = "—" if ref is None else f"{ref[0]:.1f} ± {ref[1]:.2f}"
        lines.append(
            f"| {c.family} | {c.config} | {c.runs} | {c.solved} | {c.percent:.1f} |"
            f" {_num(c.spread)} | {ref_text} | {_num(c.median_seconds, 2)} |"
            f" {_num(c.p90_seconds, 2)} | {c.errors} |"
        )
    return lines


def validation_line(rows: Sequence[RunRow]) -> str:
    solved = [r for r in rows if r.solved]
    passed = sum(r.validated is True for r in solved)
    failed = sum(r.validated is False for r in solved)
    unchecked = len(solved) - passed - failed
    return (
        f"Replay validation (the domain's validate hook on each solved plan): {passed} of"
        f" {len(solved)} solved runs passed, {failed} failed, {unchecked} not validated (a"
        " domain without a validator)."
    )


def error_lines(rows: Sequence[RunRow]) -> list[str]:
    """Per configuration, how many runs failed to run and their distinct messages."""
    by_config: dict[str, list[RunRow]] = defaultdict(list)
    for r in rows:
        if r.status in FAILURES:
            by_config[r.config].append(r)
    lines = []
    for config, failed in by_config.items():
        messages = list(dict.fromkeys(f"{r.status}: {r.message}" for r in failed))
        lines.append(f"- {config}: {len(failed)} runs")
        lines += [f"  - {m}" for m in messages[:5]]
        if len(messages) > 5:
            lines.append(f"  - ... {len(messages) - 5} more distinct messages")
    return lines


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in text)


def _colours(rows: Sequence[RunRow]) -> dict[str, str]:
    """One colour per configuration, the same in every plot."""
    return {c: f"C{i % 10}" for i, c in enumerate(dict.fromkeys(r.config for r in rows))}


def plot_solve_rate(rows: Sequence[RunRow], family: str, time_limit: float, out: Path) -> None:
    """Solve rate against planner time for ``family``: one step curve per configuration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    colours = _colours(rows)
    for config in colours:
        group = [r for r in rows if r.family == family and r.config == config]
        if not group:
            continue
        times = solved_times(group)
        xs = [0.0, *times, time_limit]
        ys = [0.0, *(100.0 * (i + 1) / len(group) for i in range(len(times)))]
        ys.append(ys[-1])
        ax.step(xs, ys, where="post", label=config, color=colours[config])
    ax.set_xlim(0, time_limit)
    ax.set_ylim(0, 100)
    ax.set_xlabel("planner time t (s)")
    ax.set_ylabel("% solved within t")
    ax.set_title(f"{family}: solve rate vs time")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def plot_time_vs_size(rows: Sequence[RunRow], out: Path) -> None:
    """Planner time against problem size (objects), solved runs, one colour per configuration;
    the line is each size's median."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    colours = _colours(rows)
    for config, colour in colours.items():
        solved = [r for r in rows if r.config == config and r.solved]
        if not solved:
            continue
        sizes_, times_ = [r.size for r in solved], [r.planner_seconds for r in solved]
        ax.scatter(sizes_, times_, s=12, alpha=0.4, color=colour)
        sizes = sorted({r.size for r in solved})
        medians = [
            statistics.median(r.planner_seconds for r in solved if r.size == s) for s in sizes
        ]
        ax.plot(sizes, medians, color=colour, label=config)
    ax.set_xlabel("problem size (objects)")
    ax.set_ylabel("planner time of solved runs (s)")
    ax.set_title("planner time vs problem size")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def write_report(
    out_dir: Path,
    rows: Sequence[RunRow],
    paper: Paper,
    meta: Mapping[str, Any],
    sources: Sequence[str] = (),
    sections: Sequence[str] = (),
) -> Path:
    """``report.md`` and its plots in ``out_dir``; the report's path.  ``meta``: what the
    evaluation was (``time_limit``, ``split``, ``seeds``, ``configs``: name -> JSON, ...);
    ``sections``: more of the report's lines, before its plots (the training-set-size curve's,
    ``lazytamp.server.evaluation.training_size``)."""
    time_limit = float(meta["time_limit"])
    cells = summarize(rows)
    families = list(dict.fromkeys(r.family for r in rows))
    plots = []
    for family in families:
        name = f"solve_rate_{_slug(family)}.png"
        plot_solve_rate(rows, family, time_limit, out_dir / name)
        plots.append((f"{family}: solve rate vs time", name))
    if rows:
        plot_time_vs_size(rows, out_dir / "time_vs_size.png")
        plots.append(("planner time vs problem size", "time_vs_size.png"))
    lines = [
        "# Evaluation report",
        "",
        f"{len(rows)} runs: {len(families)} families x"
        f" {len({r.config for r in rows})} configurations x seeds {meta.get('seeds')} on the"
        f" {meta.get('split')} split, time limit {time_limit:g} s per run.",
        "",
        "Percent solved: the runs solved within the time limit, over all runs of the family"
        " and configuration (errors count as unsolved). ± is the sample standard deviation"
        " over seeds of each seed's percent (— with one seed). Median and p90 are over the"
        " solved runs' planner times (the planner's own clock: building the problem and"
        " Algorithm 1; the replay validation is not counted).",
        "",
        *table_lines(cells, paper),
        "",
        validation_line(rows),
        "",
    ]
    if paper:
        lines += ["Paper's numbers (beside each configuration that reproduces a row):"]
        lines += [f"- {s}" for s in sources]
        lines.append("")
    errors = error_lines(rows)
    if errors:
        lines += ["## Runs that could not be done", "", *errors, ""]
    lines += list(sections)
    lines += [
        "## Plots",
        "",
        "The solve rate at time t is read from the runs' planner times under the one limit"
        f" ({time_limit:g} s): the percent of the runs solved in at most t seconds of planner"
        " time. It is what a limit of t would have given as far as a run does not depend on"
        " its limit.",
        "",
    ]
    lines += [f"![{title}]({name})" for title, name in plots]
    lines += ["", "## Configurations", ""]
    lines += [f"- `{n}`: `{j}`" for n, j in dict(meta.get("configs", {})).items()]
    if meta.get("command"):
        lines += ["", "Command:", "", "```", str(meta["command"]), "```"]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
