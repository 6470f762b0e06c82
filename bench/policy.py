"""Benchmark: policy-guided LAZY against LAZY(h_add) and the paper's ablations (paper, Section
"Results and Discussion", the table of LAZY(beam_1), LAZY(beam_10), LAZY(bfs), policy-only and
search-only), on the test split of every rearrangement family, side by side in one evaluation.

It runs (or resumes) ``lazytamp evaluate`` into ``--out`` with the configurations ``--configs``
(default: beam1 beam10 bfs policy-only search-only lazy-hadd), one seed, ``--time-limit``
seconds per run and 2 workers, then reads its ``results.csv`` and reports per family and
configuration: percent solved within each of ``--limits`` seconds (the solve rate at a shorter
limit is read from the runs' planner times: a run solved in t <= L counts as solved at L),
median / p90 planner time and expansions per solved problem, the share of solved plans that
passed replay validation, beside the paper's row; the ordering beam1 > policy-only >
search-only per family; the packaged model's training figures (validation loss and top-1, the
examples it saw) from its checkpoint; and the policy's inference time per expansion
(``bench/policy_inference.py``, run in the same invocation).

    .venv/bin/python bench/policy.py --count 50 --time-limit 90 --limits 30 90 \
        --out bench/results/policy_eval --json bench/results/policy.json

The evaluation is resumable: rerunning the command on the same ``--out`` does only the runs not
done yet, so a long benchmark can be stopped and finished later.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
FAMILIES = ("random", "clutter", "stacking", "sorting", "distractors")
CONFIGS = ("beam1", "beam10", "bfs", "policy-only", "search-only", "lazy-hadd")


def percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    v = sorted(values)
    k = (len(v) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def read_rows(out: Path) -> list[dict[str, Any]]:
    with open(out / "results.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def summarise(
    rows: list[dict[str, Any]], limits: list[float], paper: dict[tuple[str, str], float]
) -> dict[str, Any]:
    """Per configuration and family: solve rates at each limit, times, expansions, validation."""
    out: dict[str, Any] = {}
    for config in dict.fromkeys(r["config"] for r in rows):
        per: dict[str, Any] = {}
        for family in dict.fromkeys(r["family"] for r in rows):
            rs = [r for r in rows if r["config"] == config and r["family"] == family]
            solved = [r for r in rs if r["status"] == "solved"]
            times = [float(r["planner_seconds"]) for r in solved]
            per[family] = {
                "runs": len(rs),
                "percent_solved": {
                    f"{limit:g}": 100.0 * sum(t <= limit for t in times) / len(rs) if rs else None
                    for limit in limits
                },
                "median_s": statistics.median(times) if times else None,
                "p90_s": percentile(times, 0.9),
                "median_expansions": statistics.median(int(r["expansions"]) for r in solved)
                if solved
                else None,
                "validated": sum(r["validated"] == "true" for r in solved),
                "solved": len(solved),
                "errors": sum(r["status"] in ("error", "killed", "crashed") for r in rs),
                "paper_90s": paper.get((config, family)),
            }
        out[config] = per
    return out


def ordering(summary: dict[str, Any], limit: str) -> dict[str, bool | None]:
    """Per family: whether beam1 > policy-only > search-only in percent solved (the paper's
    ordering); None when a configuration is missing."""
    names = ("beam1", "policy-only", "search-only")
    if not all(n in summary for n in names):
        return {}
    out: dict[str, bool | None] = {}
    for family in summary["beam1"]:
        try:
            a, b, c = (summary[n][family]["percent_solved"][limit] for n in names)
        except KeyError:
            out[family] = None
            continue
        out[family] = None if None in (a, b, c) else a > b > c
    return out


def paper_rows() -> dict[tuple[str, str], float]:
    """(configuration name, family) -> the paper's percent solved at 90 s, from the domain's
    reference table and the named configurations' rows."""
    from lazytamp.domains.registry import get_domain
    from lazytamp.planner.configs import NAMED_CONFIGS

    plugin = get_domain("rearrangement")
    table = plugin.reference
    out: dict[tuple[str, str], float] = {}
    if table is None:
        return out
    for name in NAMED_CONFIGS.names():
        row = NAMED_CONFIGS.get(name).row
        if row is None:
            continue
        for family, (percent, _sd) in table.rows.get(row, {}).items():
            out[name, family] = percent
    return out


def model_figures() -> dict[str, Any]:
    from lazytamp.planner.policy.checkpoint import read_checkpoint_info, resolve_model

    info = read_checkpoint_info(resolve_model("default"))
    return {
        "validation_loss": info.validation.loss,
        "validation_top1": info.validation.top1,
        "best_epoch": info.validation.best_epoch,
        "epochs": info.epochs,
        "examples": info.data.examples,
        "problems": len(info.data.sources),
        "seed": info.seed,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--families", nargs="+", default=list(FAMILIES))
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS))
    ap.add_argument("--count", type=int, default=50, help="test problems per family")
    ap.add_argument("--time-limit", type=float, default=90.0)
    ap.add_argument("--limits", type=float, nargs="+", default=[30.0, 90.0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True, help="the evaluation's folder")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--no-run", action="store_true", help="report on --out without running")
    ap.add_argument("--inference-nodes", type=int, default=20)
    args = ap.parse_args(argv)
    if not args.no_run:
        cmd = [
            sys.executable, "-m", "lazytamp.server.cli", "evaluate",
            "--families", *args.families, "--split", "test", "--count", str(args.count),
            "--configs", *args.configs, "--seeds", str(args.seed),
            "--time-limit", f"{args.time_limit:g}", "--workers", str(args.workers),
            "--out", str(args.out),
        ]  # fmt: skip
        rc = subprocess.call(cmd, cwd=REPO)
        if rc not in (0, 130):
            return rc
    rows = read_rows(args.out)
    limits = [x for x in args.limits if x <= args.time_limit] or [args.time_limit]
    summary = summarise(rows, limits, paper_rows())
    from lazytamp.planner.policy.checkpoint import resolve_model

    inference = args.out / "policy_inference.json"
    subprocess.call(
        [sys.executable, str(REPO / "bench" / "policy_inference.py"),
         "--model", str(resolve_model("default")),
         "--nodes", str(args.inference_nodes), "--json", str(inference)],
        cwd=REPO,
    )  # fmt: skip
    report = {
        "evaluation": str(args.out),
        "runs": len(rows),
        "time_limit": args.time_limit,
        "limits": limits,
        "summary": summary,
        "ordering_beam1_policy_only_search_only": {
            f"{limit:g}": ordering(summary, f"{limit:g}") for limit in limits
        },
        "model": model_figures(),
        "inference": json.loads(inference.read_text()) if inference.exists() else None,
    }
    for config, per in summary.items():
        cells = []
        for family, s in per.items():
            rates = "/".join("-" if v is None else f"{v:.0f}" for v in s["percent_solved"].values())
            cells.append(f"{family} {rates}% ({s['runs']})")
        print(f"{config:<14} " + "  ".join(cells))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
