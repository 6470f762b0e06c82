"""Benchmark: a warm start from Φ against a cold run, problem by problem (paper Sec. IV-C, Φ).

Each problem (``--family``, test split, generator seeds ``--seed`` .. ``--seed + --count - 1``)
is solved cold by LAZY(A*, h_add) with feedback (the default ``LazyConfig``), then again
warm from the Φ its cold run left, once per ``--rules`` entry:

- ``prior``: the Φ as a prior (``InMemoryFeasibility(prior=...)``, read through
  ``lazytamp.planner.lazy.feasibility.phi_with_prior``: the prior's counts weigh at most
  ``PRIOR_STRENGTH`` attempts per key);
- ``prior@M``: the same with strength M instead (e.g. ``prior@0.1,prior@1`` side by side);
- ``prior-g``: the prior in g only: the feedback-cost heuristic does not learn the prior's
  failures (``FeedbackCostHeuristic``), as before h learned them;
- ``raw``: the Φ as this run's own counts (the rule before the prior, for comparison).

Every run is one spawned process (pybullet worlds never share a process), one at a time, the
cold and warm runs of a problem back to back.  Times are wall (``seconds``) and CPU
(``cpu_seconds``, ``time.process_time`` of the ``lazy`` call: steadier on a shared machine).
Per problem the JSON holds each run's status, skeletons, expansions, stream evaluations and
times, and the warm prior's size (keys, keys with φ < 1 by the raw rule, the largest raw c);
the summary gives solved counts, medians and the warm / cold CPU ratio per problem solved by both.
``--goal-edit`` also solves each problem's scene with an edited goal (``edit_goal``: the last
goal atom dropped, or a single atom's table moved to the next table), cold and warm from the
*original* problem's Φ: Φ shared by different problems of one scene (``"edit"`` in the JSON).

    .venv/bin/python bench/warm_start.py --count 10 --seed 7000 --time-limit 30 --json OUT
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import statistics
import time
from pathlib import Path
from typing import Any


def _g_only() -> type:
    """``InMemoryFeasibility`` whose prior the feedback-cost heuristic never learns (rule
    ``prior-g``: the prior in g only, the rule before h learned it)."""
    from lazytamp.planner.lazy.feasibility import InMemoryFeasibility

    class GOnly(InMemoryFeasibility):
        def prior_failures(self) -> frozenset[str]:
            return frozenset()

    return GOnly


def solve_one(doc_json: dict[str, Any], time_limit: float, prior: Any, rule: str, out: Any) -> None:
    """Worker process: plan one problem cold (``prior`` None) or warm; put a result dict."""
    from lazytamp.domains.rearrangement.plugin import PLUGIN
    from lazytamp.domains.registry import ProblemDocument
    from lazytamp.planner.lazy.algorithm import lazy
    from lazytamp.planner.lazy.feasibility import (
        PRIOR_STRENGTH,
        InMemoryFeasibility,
        phi_of_counts,
    )
    from lazytamp.planner.structs import LazyConfig

    _GOnly = _g_only()
    doc = ProblemDocument.model_validate(doc_json)
    res: dict[str, Any] = {"name": doc.name, "rule": rule}
    try:
        problem, _ = PLUGIN.build_streams(PLUGIN.check(doc), seed=0)
        if prior is None:
            table = InMemoryFeasibility()
        elif rule == "raw":
            table = InMemoryFeasibility({k: (a, s) for k, a, s in prior})
        else:
            strength = float(rule.partition("@")[2] or PRIOR_STRENGTH)
            kind = InMemoryFeasibility if rule.startswith("prior@") or rule == "prior" else _GOnly
            table = kind(prior=[tuple(r) for r in prior], prior_strength=strength)
        if prior:
            res["prior_keys"] = len(prior)
            res["prior_failing"] = sum(1 for _, a, s in prior if s < a)
            res["prior_max_raw_cost"] = max(1 / phi_of_counts(a, s) for _, a, s in prior)
        t, c = time.perf_counter(), time.process_time()
        result = lazy(problem, LazyConfig(), time_limit=time_limit, seed=0, feasibility=table)
        res.update(
            seconds=time.perf_counter() - t,
            cpu_seconds=time.process_time() - c,
            status=result.status,
            solved=result.solved,
            skeletons=result.stats.skeletons,
            expansions=result.stats.expansions,
            stream_evaluations=result.stats.stream_evaluations,
        )
        if prior is None:
            res["phi"] = [list(r) for r in table.items()]
    except Exception as exc:  # noqa: BLE001 - a crash is a result to report
        res.update(status="error", solved=False, message=f"{type(exc).__name__}: {exc}")
    out.put(res)


def run(doc: dict[str, Any], time_limit: float, prior: Any, rule: str) -> dict[str, Any]:
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    proc = ctx.Process(target=solve_one, args=(doc, time_limit, prior, rule, out), daemon=True)
    proc.start()
    try:
        res: dict[str, Any] = out.get(timeout=time_limit + 120)
    except Exception:  # noqa: BLE001 - a hung or killed worker counts as unsolved
        res = {"name": doc["name"], "rule": rule, "status": "error", "solved": False}
    proc.join(5)
    if proc.is_alive():
        proc.kill()
    return res


def edit_goal(doc: dict[str, Any]) -> dict[str, Any]:
    """The same scene with another goal: the last of several goal atoms dropped, else the one
    atom's support moved to the next table of the scene."""
    out = json.loads(json.dumps(doc))
    goal = out["goal"]
    if len(goal) > 1:
        goal.pop()
    else:
        tables = list(out["scene"]["tables"])
        names = [t["name"] if isinstance(t, dict) else t for t in tables]
        atom = goal[0]
        if atom[-1] in names:
            atom[-1] = names[(names.index(atom[-1]) + 1) % len(names)]
    out["name"] = f"{doc['name']}-edit"
    return out


def summarize(rows: list[dict[str, Any]], rules: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {"cold_solved": sum(r["cold"]["solved"] for r in rows)}
    for rule in rules:
        both = [r for r in rows if r["cold"]["solved"] and r[rule]["solved"]]
        ratios = [r[rule]["cpu_seconds"] / max(r["cold"]["cpu_seconds"], 1e-9) for r in both]
        lost = [r["name"] for r in rows if r["cold"]["solved"] and not r[rule]["solved"]]
        gained = [r["name"] for r in rows if r[rule]["solved"] and not r["cold"]["solved"]]
        out[rule] = {
            "solved": sum(r[rule]["solved"] for r in rows),
            "lost": lost,
            "gained": gained,
            "cpu_ratio_median": statistics.median(ratios) if ratios else None,
            "cpu_ratio_max": max(ratios) if ratios else None,
            "skeletons_cold_median": statistics.median([r["cold"]["skeletons"] for r in both])
            if both
            else None,
            "skeletons_warm_median": statistics.median([r[rule]["skeletons"] for r in both])
            if both
            else None,
            "zero_skeleton_runs": sum(1 for r in rows if r[rule].get("skeletons", 0) == 0),
        }
    return out


def main() -> None:
    from lazytamp.domains.rearrangement.generators import generate_problem

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--family", default="clutter")
    ap.add_argument("--seed", type=int, default=7000)
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument(
        "--rules", default="prior", help="comma-separated: prior, prior@M, prior-g, raw"
    )
    ap.add_argument("--goal-edit", action="store_true", help="also cold vs warm after a goal edit")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    rules = [r for r in args.rules.split(",") if r]
    rows: list[dict[str, Any]] = []
    for seed in range(args.seed, args.seed + args.count):
        doc = generate_problem(args.family, "test", seed).model_dump(mode="json")
        cold = run(doc, args.time_limit, None, "cold")
        row: dict[str, Any] = {"name": doc["name"], "cold": cold}
        prior = cold.pop("phi", [])
        for rule in rules:
            row[rule] = run(doc, args.time_limit, prior, rule)
        if args.goal_edit:
            edited = edit_goal(doc)
            edit: dict[str, Any] = {"name": edited["name"], "goal": edited["goal"]}
            edit["cold"] = run(edited, args.time_limit, None, "cold")
            edit["cold"].pop("phi", None)
            for rule in rules:
                edit[rule] = run(edited, args.time_limit, prior, rule)
            row["edit"] = edit
        rows.append(row)
        line = "  ".join(
            f"{k}: {row[k]['status']} {row[k].get('skeletons')}sk {row[k].get('cpu_seconds', 0):.2f}s"
            for k in ["cold", *rules]
        )
        print(f"{doc['name']}  {line}", flush=True)
        if args.goal_edit:
            e = row["edit"]
            line = "  ".join(
                f"{k}: {e[k]['status']} {e[k].get('skeletons')}sk {e[k].get('cpu_seconds', 0):.2f}s"
                for k in ["cold", *rules]
            )
            print(f"  goal edit {e['goal']}  {line}", flush=True)
        if args.json is not None:  # written after every problem: a cut-short run keeps its rows
            summary = summarize(rows, rules)
            if args.goal_edit:
                summary["edit"] = summarize([r["edit"] for r in rows], rules)
            report = {"time_limit": args.time_limit, "summary": summary, "problems": rows}
            args.json.write_text(json.dumps(report, indent=1))
    print(json.dumps(summarize(rows, rules), indent=1))


if __name__ == "__main__":
    main()
