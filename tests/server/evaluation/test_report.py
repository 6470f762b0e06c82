"""The evaluation's report: percent solved, spread over seeds, times, the paper beside it."""

from __future__ import annotations

from lazytamp.server.evaluation.report import (
    seed_spread,
    summarize,
    table_lines,
    validation_line,
    write_report,
)
from lazytamp.server.evaluation.runs import RunRow


def _row(family: str, config: str, seed: int, problem: str, seconds: float | None) -> RunRow:
    """A solved run taking ``seconds``; None: a run that reached its limit."""
    return RunRow(
        family,
        problem,
        int(problem[1:]),
        config,
        seed,
        "solved" if seconds is not None else "deadline",
        planner_seconds=seconds if seconds is not None else 10.0,
        expansions=1,
        skeletons=1,
        stream_evaluations=1,
        validated=True if seconds is not None else None,
        time_limit=10.0,
    )


ROWS = [
    # family a, config x: seed 0 solves 2 of 2, seed 1 solves 1 of 2 -> 75 %, sd 35.36
    _row("a", "x", 0, "p1", 1.0),
    _row("a", "x", 0, "p2", 3.0),
    _row("a", "x", 1, "p1", 2.0),
    _row("a", "x", 1, "p2", None),
    _row("a", "y", 0, "p1", None),
    _row("b", "x", 0, "p3", 4.0),
]


def test_summarize_percent_spread_and_times():
    cells = {(c.family, c.config): c for c in summarize(ROWS)}
    assert list(cells) == [("a", "x"), ("a", "y"), ("b", "x")]
    ax = cells[("a", "x")]
    assert (ax.runs, ax.solved, ax.percent) == (4, 3, 75.0)
    assert abs(ax.spread - 35.3553) < 1e-3
    assert ax.median_seconds == 2.0 and abs(ax.p90_seconds - 2.8) < 1e-9
    ay = cells[("a", "y")]
    assert (ay.solved, ay.percent, ay.spread, ay.median_seconds) == (0, 0.0, None, None)
    assert seed_spread(ROWS[:2]) is None


def test_table_puts_the_paper_beside_a_configuration_that_has_a_row():
    lines = table_lines(summarize(ROWS), {("a", "x"): (91.8, 1.1)})
    assert lines[2] == "| a | x | 4 | 3 | 75.0 | 35.4 | 91.8 ± 1.10 | 2.00 | 2.80 | 0 |"
    assert lines[3] == "| a | y | 1 | 0 | 0.0 | — | — | — | — | 0 |"
    unchecked = RunRow("b", "p9", 1, "x", 0, "solved", 1.0, 1, 1, 1, None, 10.0)
    failed = RunRow("b", "p8", 1, "x", 0, "solved", 1.0, 1, 1, 1, False, 10.0)
    line = validation_line([*ROWS, unchecked, failed])
    assert "4 of 6 solved runs passed, 1 failed, 1 not validated" in line


def test_write_report_writes_the_markdown_and_plots(tmp_path):
    meta = {"time_limit": 10.0, "split": "test", "seeds": [0, 1], "configs": {"x": "{}"}}
    path = write_report(tmp_path, ROWS, {("a", "x"): (91.8, 1.1)}, meta, ["the paper, table 1"])
    text = path.read_text()
    assert "| a | x | 4 | 3 | 75.0 |" in text and "- the paper, table 1" in text
    assert "planner times" in text
    for name in ("solve_rate_a.png", "solve_rate_b.png", "time_vs_size.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG" and f"({name})" in text
