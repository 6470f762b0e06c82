"""``lazytamp evaluate``: every run present, the report matching the CSV, resuming a folder
(nothing redone; a deleted or cut-short row redone) and bad input."""

from __future__ import annotations

import csv
import io
import itertools
import json
import re
import statistics
from pathlib import Path

import pytest

from lazytamp.server.cli import main

FAMILIES = ["growing", "bottleneck"]  # one small family of each 2-D domain
CONFIGS = ["lazy-hadd", '{"n_max": 2, "heuristic_costs": "unit"}']
SEEDS = [0, 1]


def _evaluate(out: Path, *extra: str) -> int:
    return main(
        [
            "evaluate",
            "--families",
            *FAMILIES,
            "--count",
            "2",
            "--configs",
            *CONFIGS,
            "--seeds",
            *map(str, SEEDS),
            "--time-limit",
            "20",
            "--workers",
            "2",
            "--out",
            str(out),
            "--quiet",
            *extra,
        ]
    )


def _rows(out: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO((out / "results.csv").read_text())))


def _key(row: dict[str, str]) -> tuple[str, str, str, str]:
    return (row["family"], row["problem"], row["config"], row["seed"])


def _p90(values: list[float]) -> float:
    """The 90th percentile with linear interpolation between closest ranks."""
    xs = sorted(values)
    pos = 0.9 * (len(xs) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (pos - lo)


def _expected_table(rows: list[dict[str, str]]) -> dict[tuple[str, str], list[str]]:
    """The report's table recomputed from the CSV: (family, config) -> its cells."""
    table = {}
    for family, config in {(r["family"], r["config"]) for r in rows}:
        group = [r for r in rows if r["family"] == family and r["config"] == config]
        solved = [r for r in group if r["status"] == "solved"]
        per_seed = [
            100 * sum(r["status"] == "solved" for r in g) / len(g)
            for g in (
                [r for r in group if r["seed"] == s] for s in sorted({r["seed"] for r in group})
            )
        ]
        times = [float(r["planner_seconds"]) for r in solved]
        table[(family, config)] = [
            str(len(group)),
            str(len(solved)),
            f"{100 * len(solved) / len(group):.1f}",
            f"{statistics.stdev(per_seed):.1f}" if len(per_seed) > 1 else "—",
            "—",  # no paper row for these domains
            f"{statistics.median(times):.2f}" if times else "—",
            f"{_p90(times):.2f}" if times else "—",
            str(sum(r["status"] in ("error", "killed", "crashed") for r in group)),
        ]
    return table


def _report_table(report: str) -> dict[tuple[str, str], list[str]]:
    lines = [ln for ln in report.splitlines() if ln.startswith("| ") and "---" not in ln]
    cells = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines[1:]]
    return {(c[0], c[1]): c[2:] for c in cells}


@pytest.mark.slow
def test_evaluate_writes_every_row_and_the_report_and_resumes(tmp_path, capsys):
    out = tmp_path / "eval"
    assert _evaluate(out) == 0
    printed = capsys.readouterr().out
    assert "16 runs: 0 done already, 16 to do" in printed
    rows = _rows(out)
    configs = sorted({r["config"] for r in rows})
    assert len(configs) == 2 and "lazy-hadd" in configs
    custom = next(c for c in configs if c != "lazy-hadd")
    assert re.fullmatch(r"custom-[0-9a-f]{8}", custom)
    problems = {f: sorted({r["problem"] for r in rows if r["family"] == f}) for f in FAMILIES}
    assert all(len(p) == 2 for p in problems.values())
    expected = {
        (f, p, c, str(s))
        for f in FAMILIES
        for p, c, s in itertools.product(problems[f], configs, SEEDS)
    }
    assert len(rows) == len(expected)  # one row per run, none twice
    assert {_key(r) for r in rows} == expected
    assert all(r["status"] in ("solved", "deadline", "no_skeleton") for r in rows)
    solved = [r for r in rows if r["status"] == "solved"]
    assert solved, "the small problems are solved within 20 s"
    assert all(r["validated"] == "true" for r in solved)  # both domains replay their plans
    assert all(int(r["size"]) >= 1 for r in rows)
    assert json.loads((out / "results.json").read_text()) and len(
        json.loads((out / "results.json").read_text())
    ) == len(rows)

    report = (out / "report.md").read_text()
    assert _report_table(report) == _expected_table(rows)
    assert f"{len(solved)} of {len(solved)} solved runs passed" in report
    for name in ("solve_rate_growing.png", "solve_rate_bottleneck.png", "time_vs_size.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
        assert f"({name})" in report

    # a rerun does nothing new: no row is finished again, no plan rewritten
    before = (out / "results.csv").read_text()
    plans = {p: p.stat().st_mtime_ns for p in (out / "plans").rglob("*.json")}
    assert len(plans) == len(solved)
    assert _evaluate(out) == 0
    assert "16 runs: 16 done already, 0 to do" in capsys.readouterr().out
    assert (out / "results.csv").read_text() == before
    assert {p: p.stat().st_mtime_ns for p in (out / "plans").rglob("*.json")} == plans

    # a deleted row and a row cut short (an evaluation killed while writing it) are redone
    lines = before.splitlines()
    deleted, cut = lines[1], lines[2]
    kept = [lines[0], *lines[3:], cut[: len(cut) // 3]]
    (out / "results.csv").write_text("\n".join(kept) + "\n")
    assert _evaluate(out) == 0
    assert "16 runs: 14 done already, 2 to do" in capsys.readouterr().out
    after = {_key(r): r for r in _rows(out)}
    old = {_key(r): r for r in csv.DictReader(io.StringIO(before))}
    assert after.keys() == old.keys()
    redone = {k for k in after if after[k]["finished"] != old[k]["finished"]}
    assert redone == {
        _key(r) for r in csv.DictReader(io.StringIO("\n".join([lines[0], deleted, cut])))
    }
    assert all(after[k]["finished"] > old[k]["finished"] for k in redone)
    assert _report_table((out / "report.md").read_text()) == _expected_table(_rows(out))

    # a row that is an error is kept, unless --redo-errors asks to do it again
    text = (out / "results.csv").read_text().splitlines()
    first = next(csv.DictReader(io.StringIO("\n".join(text[:2]))))
    text[1] = text[1].replace(f",{first['status']},", ",error,", 1)
    (out / "results.csv").write_text("\n".join(text) + "\n")
    assert _evaluate(out) == 0
    assert "16 done already, 0 to do" in capsys.readouterr().out
    assert _rows(out)[0]["status"] == "error"
    assert _evaluate(out, "--redo-errors") == 0
    assert "16 runs: 15 done already, 1 to do" in capsys.readouterr().out
    again = {_key(r): r for r in _rows(out)}
    assert len(again) == 16 and again[_key(first)]["status"] == first["status"]
    assert again[_key(first)]["finished"] > first["finished"]


def test_bad_input_exits_2_naming_the_problem(tmp_path, capsys):
    out = tmp_path / "eval"
    base = ["evaluate", "--count", "1", "--out", str(out), "--quiet"]
    assert main([*base, "--families", "no-such-family"]) == 2
    err = capsys.readouterr().err
    assert "unknown family 'no-such-family'" in err and "growing (pickplace2d)" in err
    assert main([*base, "--families", "growing", "--configs", "no-such-config"]) == 2
    assert "unknown configuration 'no-such-config'" in capsys.readouterr().err
    assert main([*base, "--families", "growing", "--configs", '{"beam_width": 0}']) == 2
    assert "beam_width" in capsys.readouterr().err
    assert main([*base, "--families", "growing", "--configs", '{"n_max": ']) == 2
    assert "--configs" in capsys.readouterr().err
    assert main([*base, "--families", "growing", "--time-limit", "0"]) == 2
    assert "--time-limit" in capsys.readouterr().err
    assert main([*base, "--families", "growing", "--executor", "nowhere"]) == 2
    assert "unknown executor 'nowhere'" in capsys.readouterr().err
    out.mkdir()
    (out / "evaluation.json").write_text(json.dumps({"time_limit": 5.0, "split": "test"}))
    assert main([*base, "--families", "growing", "--time-limit", "6"]) == 2
    assert "--time-limit 5" in capsys.readouterr().err
    assert not (out / "results.csv").exists()
    # a problem file of the folder that no longer reads
    family = {"domain": "pickplace2d", "problem_seed": 0, "problems": ["x"]}
    manifest = {"time_limit": 5.0, "split": "test", "families": {"growing": family}}
    (out / "evaluation.json").write_text(json.dumps(manifest))
    (out / "problems" / "growing").mkdir(parents=True)
    bad = out / "problems" / "growing" / "x.json"
    bad.write_text('{"domain": "pickplace2d",\n oops}')
    assert main([*base, "--families", "growing", "--time-limit", "5"]) == 2
    assert f"{bad}:2:2: invalid JSON" in capsys.readouterr().err
    bad.write_text('{"domain": "pickplace2d", "scene": {}, "goal": []}')
    assert main([*base, "--families", "growing", "--time-limit", "5"]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: " in err and "Traceback" not in err
