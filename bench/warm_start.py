"""Benchmark: a warm start from Φ against a cold run, problem by problem (paper Sec. IV-C, Φ).

Each problem (``--family``, test split, generator seeds ``--seed`` .. ``--seed + --count - 1``)
is solved cold by LAZY(A*, h_add) with feedback (the default ``LazyConfig``), then again
warm from the Φ its cold run left, once per ``--rules`` entry:

- ``prior``: the Φ as a prior (``InMemoryFeasibility(prior=...)``, read through
  ``lazytamp.planner.lazy.feasibility.phi_with_prior``: keys that ever succeeded carry no
  penalty, the others weigh at most m attempts, m as the run chooses it: 3 where the
  feedback-cost heuristic learns the prior, else 1);
- ``prior@M``: the same with strength M instead (e.g. ``prior@0.1,prior@1`` side by side);
- ``prior-g``: the prior in g only, m = 1: the feedback-cost heuristic does not learn the
  prior's failures (``FeedbackCostHeuristic``), the ablation of h learning them;
- ``raw``: the Φ as this run's own counts (the rule before the prior, for comparison);
- ``RULE+replay`` (e.g. ``prior+replay``): RULE, and the warm refinement replays the samples of
  the cold run's plan (``lazytamp.planner.lazy.replay``: per CG key, outputs that succeeded in
  the returned plan, tried first when their inputs match; none when the cold run found none);
  without ``+replay`` a warm run samples from scratch (``LazyConfig(replay=False)``);
- ``RULE+replay-all``: the same, replaying every success the cold run kept (each prior sample
  taken as a plan's: the ablation of replaying only a plan's samples).

Every run is one spawned process (pybullet worlds never share a process), one at a time, the
cold and warm runs of a problem back to back.  Times are wall (``seconds``) and CPU
(``cpu_seconds``, ``time.process_time`` of the ``lazy`` call: steadier on a shared machine).
``--repeat K`` runs every solved (problem, rule) K times, cold and warm interleaved, and
takes the median time (a sub-second solve varies up to 2x between identical runs here).
Per problem the JSON holds each run's status, skeletons, expansions, stream evaluations and
times (and samples replayed), and the warm prior's size (keys, keys with φ < 1 by the raw rule,
the largest raw c, samples);
the summary gives solved counts, medians and the warm / cold CPU ratio per problem solved by both.
``--goal-edit`` also solves each problem's scene with an edited goal (``edit_goal``: the last
goal atom dropped, or a single atom's table moved to the next table), cold and warm from the
*original* problem's Φ: Φ shared by different problems of one scene (``"edit"`` in the JSON).

    .venv/bin/python bench/warm_start.py --family clutter,stacking --count 20 --seed 7200 \
        --time-limit 30 --rules prior,prior+replay --goal-edit --repeat 3 --json OUT [--resume]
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
    """Worker process: plan one problem cold (``prior`` None) or warm from ``prior`` (the cold
    run's ``{"phi": rows, "samples": rows}``); put a result dict."""
    from lazytamp.domains.rearrangement.plugin import PLUGIN
    from lazytamp.domains.registry import ProblemDocument
    from lazytamp.planner.lazy.algorithm import lazy
    from lazytamp.planner.lazy.feasibility import (
        PRIOR_STRENGTH,
        InMemoryFeasibility,
        phi_of_counts,
    )
    from lazytamp.planner.lazy.replay import Sample
    from lazytamp.planner.structs import LazyConfig

    _GOnly = _g_only()
    doc = ProblemDocument.model_validate(doc_json)
    res: dict[str, Any] = {"name": doc.name, "rule": rule}
    base, _, variant = rule.partition("+")
    replay = variant in ("replay", "replay-all")
    try:
        problem, _ = PLUGIN.build_streams(PLUGIN.check(doc), seed=0)
        phi = prior["phi"] if prior is not None else []
        every = variant == "replay-all"  # each kept success replayed as if a plan's
        samples = [
            (k, Sample(i, o, bool(p) or every)) for k, i, o, p in (prior or {}).get("samples", [])
        ]
        samples = samples if replay else []
        if prior is None:
            table = InMemoryFeasibility()
        elif base == "raw":
            table = InMemoryFeasibility({k: (a, s) for k, a, s in phi}, prior_samples=samples)
        else:
            # "prior": m as the run chooses it; "prior@M": M; "prior-g": m = 1, h never told
            given = base.partition("@")[2]
            strength = float(given) if given else (PRIOR_STRENGTH if base == "prior-g" else None)
            kind = _GOnly if base == "prior-g" else InMemoryFeasibility
            table = kind(
                prior=[tuple(r) for r in phi], prior_strength=strength, prior_samples=samples
            )
        if phi:
            res["prior_keys"] = len(phi)
            res["prior_failing"] = sum(1 for _, a, s in phi if s < a)
            res["prior_max_raw_cost"] = max(1 / phi_of_counts(a, s) for _, a, s in phi)
            res["prior_samples"] = len(samples)
        config = LazyConfig(replay=replay)
        t, c = time.perf_counter(), time.process_time()
        result = lazy(problem, config, time_limit=time_limit, seed=0, feasibility=table)
        res.update(
            seconds=time.perf_counter() - t,
            cpu_seconds=time.process_time() - c,
            status=result.status,
            solved=result.solved,
            skeletons=result.stats.skeletons,
            expansions=result.stats.expansions,
            stream_evaluations=result.stats.stream_evaluations,
            samples_replayed=result.stats.samples_replayed,
        )
        if prior is None:
            res["phi"] = [list(r) for r in table.items()]
            res["samples"] = [[k, s.inputs, s.outputs, s.in_plan] for k, s in table.samples()]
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


def repeat_solved(
    entry: dict[str, Any],
    doc: dict[str, Any],
    time_limit: float,
    prior: Any,
    rules: list[str],
    repeat: int,
) -> None:
    """Run again, ``repeat - 1`` more times and cold and warm interleaved, every run of ``entry``
    that solved; keep each run's CPU and wall times (``*_runs``) and report their medians.  A
    sub-second solve varies up to 2x between identical runs on a shared machine, so a single
    pair's ratio says little.  Statuses of the repeats are kept (``status_runs``)."""
    keys = [k for k in ("cold", *rules) if entry[k].get("solved")]
    for key in keys:
        entry[key]["cpu_seconds_runs"] = [entry[key]["cpu_seconds"]]
        entry[key]["seconds_runs"] = [entry[key]["seconds"]]
        entry[key]["status_runs"] = [entry[key]["status"]]
    for _ in range(repeat - 1):
        for key in keys:
            again = run(doc, time_limit, None if key == "cold" else prior, key)
            for field in ("cpu_seconds", "seconds", "status"):
                entry[key][f"{field}_runs"].append(again.get(field))
    for key in keys:
        for field in ("cpu_seconds", "seconds"):
            times = [t for t in entry[key][f"{field}_runs"] if t is not None]
            entry[key][field] = statistics.median(times)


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


def _quantile(values: list[float], q: float) -> float | None:
    """The q-quantile of ``values`` (nearest rank), None for none."""
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))]


def _runs(rows: list[dict[str, Any]], key: str, field: str) -> list[float]:
    return [float(r[key][field]) for r in rows if r[key].get(field) is not None]


def summarize(rows: list[dict[str, Any]], rules: list[str]) -> dict[str, Any]:
    """Per rule: solved counts and sets against cold, CPU time (median, p90) of the runs both
    solved, the warm / cold CPU ratio per problem (median, p90, max), skeletons and stream
    evaluations (medians over the problems both solved)."""
    cold_solved = [r for r in rows if r["cold"]["solved"]]
    out: dict[str, Any] = {
        "problems": len(rows),
        "cold_solved": len(cold_solved),
        "cold_cpu_median": _quantile(_runs(cold_solved, "cold", "cpu_seconds"), 0.5),
        "cold_cpu_p90": _quantile(_runs(cold_solved, "cold", "cpu_seconds"), 0.9),
    }
    for rule in rules:
        both = [r for r in rows if r["cold"]["solved"] and r[rule]["solved"]]
        ratios = [r[rule]["cpu_seconds"] / max(r["cold"]["cpu_seconds"], 1e-9) for r in both]
        wall = [r[rule]["seconds"] / max(r["cold"]["seconds"], 1e-9) for r in both]
        out[rule] = {
            "solved": sum(r[rule]["solved"] for r in rows),
            "lost": [r["name"] for r in rows if r["cold"]["solved"] and not r[rule]["solved"]],
            "gained": [r["name"] for r in rows if r[rule]["solved"] and not r["cold"]["solved"]],
            "cpu_median": _quantile(_runs(both, rule, "cpu_seconds"), 0.5),
            "cpu_p90": _quantile(_runs(both, rule, "cpu_seconds"), 0.9),
            "cold_cpu_median_on_both": _quantile(_runs(both, "cold", "cpu_seconds"), 0.5),
            "cold_cpu_p90_on_both": _quantile(_runs(both, "cold", "cpu_seconds"), 0.9),
            "cpu_ratio_median": _quantile(ratios, 0.5),
            "cpu_ratio_p90": _quantile(ratios, 0.9),
            "cpu_ratio_max": max(ratios) if ratios else None,
            "cpu_ratio_worst": max(
                both, key=lambda r: r[rule]["cpu_seconds"] / max(r["cold"]["cpu_seconds"], 1e-9)
            )["name"]
            if both
            else None,
            "wall_ratio_median": _quantile(wall, 0.5),
            "wall_ratio_max": max(wall) if wall else None,
            "skeletons_cold_median": _quantile(_runs(both, "cold", "skeletons"), 0.5),
            "skeletons_warm_median": _quantile(_runs(both, rule, "skeletons"), 0.5),
            "stream_evaluations_cold_median": _quantile(
                _runs(both, "cold", "stream_evaluations"), 0.5
            ),
            "stream_evaluations_warm_median": _quantile(
                _runs(both, rule, "stream_evaluations"), 0.5
            ),
            "samples_replayed_warm_median": _quantile(_runs(both, rule, "samples_replayed"), 0.5),
            "zero_skeleton_runs": sum(1 for r in rows if r[rule].get("skeletons", 0) == 0),
        }
    return out


def _line(row: dict[str, Any], keys: list[str]) -> str:
    return "  ".join(
        f"{k}: {row[k]['status']} {row[k].get('skeletons')}sk {row[k].get('cpu_seconds', 0):.2f}s"
        for k in keys
    )


def _report(rows: list[dict[str, Any]], rules: list[str], goal_edit: bool) -> dict[str, Any]:
    """The summary per family and over all, with the goal edits' apart."""
    families = sorted({r["family"] for r in rows})
    summary: dict[str, Any] = {"all": summarize(rows, rules)}
    for family in families:
        summary[family] = summarize([r for r in rows if r["family"] == family], rules)
    if goal_edit:
        edits = [r["edit"] for r in rows if "edit" in r]
        summary["edit"] = {"all": summarize(edits, rules)}
        for family in families:
            summary["edit"][family] = summarize(
                [r["edit"] for r in rows if "edit" in r and r["family"] == family], rules
            )
    return summary


def main() -> None:
    from lazytamp.domains.rearrangement.generators import generate_problem

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--family", default="clutter", help="comma-separated families, interleaved")
    ap.add_argument("--seed", type=int, default=7000)
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument(
        "--rules",
        default="prior",
        help="comma-separated: prior, prior@M, prior-g, raw, each also as RULE+replay or"
        " RULE+replay-all",
    )
    ap.add_argument("--goal-edit", action="store_true", help="also cold vs warm after a goal edit")
    ap.add_argument(
        "--repeat", type=int, default=1, help="runs per solved (problem, rule): median CPU time"
    )
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument(
        "--resume", action="store_true", help="keep the problems already in --json, do the rest"
    )
    args = ap.parse_args()
    rules = [r for r in args.rules.split(",") if r]
    families = [f for f in args.family.split(",") if f]
    rows: list[dict[str, Any]] = []
    done: set[str] = set()
    if args.json is not None and args.json.exists() and args.resume:
        rows = json.loads(args.json.read_text())["problems"]
        done = {r["name"] for r in rows}
    for seed in range(args.seed, args.seed + args.count):
        for family in families:  # interleaved: each family's problem of this seed in turn
            doc = generate_problem(family, "test", seed).model_dump(mode="json")
            if doc["name"] in done:
                continue
            cold = run(doc, args.time_limit, None, "cold")
            row: dict[str, Any] = {"name": doc["name"], "family": family, "cold": cold}
            prior = {"phi": cold.pop("phi", []), "samples": cold.pop("samples", [])}
            for rule in rules:
                row[rule] = run(doc, args.time_limit, prior, rule)
            repeat_solved(row, doc, args.time_limit, prior, rules, args.repeat)
            print(f"{doc['name']}  {_line(row, ['cold', *rules])}", flush=True)
            if args.goal_edit:
                edited = edit_goal(doc)
                edit: dict[str, Any] = {"name": edited["name"], "goal": edited["goal"]}
                edit["cold"] = run(edited, args.time_limit, None, "cold")
                edit["cold"].pop("phi", None)
                edit["cold"].pop("samples", None)
                for rule in rules:
                    edit[rule] = run(edited, args.time_limit, prior, rule)
                repeat_solved(edit, edited, args.time_limit, prior, rules, args.repeat)
                row["edit"] = edit
                print(f"  goal edit {edit['goal']}  {_line(edit, ['cold', *rules])}", flush=True)
            rows.append(row)
            if args.json is not None:  # written after every problem: a cut-short run keeps rows
                report = {
                    "time_limit": args.time_limit,
                    "rules": rules,
                    "summary": _report(rows, rules, args.goal_edit),
                    "problems": rows,
                }
                args.json.write_text(json.dumps(report, indent=1))
    print(json.dumps(_report(rows, rules, args.goal_edit), indent=1))


if __name__ == "__main__":
    main()
