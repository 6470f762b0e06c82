"""Benchmark of the browser workbench, against a real ``lazytamp serve`` (a subprocess on a free
127.0.0.1 port with a temporary database, as bench/server.py starts it) and headless Debian
Chromium (the launch flags of tests/browser.py):

1. page usable: from navigating to ``/`` until ``document.body.dataset.ready == "true"`` and the
   problems table shows (median of ``--trials`` fresh browser contexts; target <= 2 s);
2. event-to-DOM latency while a run of a rearrangement Clutter test problem streams its
   events (LAZY, paper Algorithm 1; the run view records, per event, the seconds from the
   event's creation time ``t`` to its DOM update in ``window.lazytampMetrics.eventLatencies``);
   the page selects the run while it is still queued behind a short warm-up run on the one
   worker, so every event it shows is live; median and p90 (targets <= 100 ms, <= 250 ms);
3. the search-tree panel's first render on a stored 20,000-node tree (a synthetic run stored
   with the db/queries.py functions before the server starts): from selecting the run with
   the tree tab open until ``[data-testid=tree-ready]`` (median of ``--trials``; target <= 1 s).

    .venv/bin/python bench/workbench.py [--json out.json] [--trials 5] [--nodes 20000]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
TARGETS = {
    "page_usable_s": ("<=", 2.0),
    "event_to_dom_median_ms": ("<=", 100.0),
    "event_to_dom_p90_ms": ("<=", 250.0),
    "tree_first_render_s": ("<=", 1.0),
}
STATE_JS = "/static/js/state.js"

# ---------------------------------------------------------------- a synthetic stored tree


def synthetic_tree_events(
    n_nodes: int, root_children: int = 250, branching: int = 4, skeletons: int = 20
) -> list[dict[str, Any]]:
    """The events of a search tree of ``n_nodes`` nodes: a root with ``root_children``
    children, then ``branching`` children per node, level by level (node ids in that order);
    ``skeletons`` of the deepest nodes end skeletons (the last refined, the others failed at
    their last action, each with a one-instance CG whose stream failed)."""
    events: list[dict[str, Any]] = []
    depth = [0] * n_nodes
    kids = [0] * n_nodes
    parents: list[int | None] = [None]
    for i in range(1, n_nodes):
        parent = 0 if i <= root_children else (i - root_children - 1) // branching + 1
        parents.append(parent)
        depth[i] = depth[parent] + 1
        kids[parent] += 1
    for i in range(n_nodes):
        events.append(
            {
                "kind": "node_expanded",
                "node_id": i,
                "parent_id": parents[i],
                "action": None if i == 0 else f"(move n{parents[i]} n{i})",
                "depth": depth[i],
                "priority": float(depth[i]) + (i % 97) / 97,
                "children": kids[i],
                "t": 0.0,
            }
        )
    for s, node in enumerate(range(max(1, n_nodes - skeletons), n_nodes)):
        events += _skeleton_events(s, node, events, last=(node == n_nodes - 1))
    return events


def _skeleton_events(
    sid: int, node: int, expanded: list[dict[str, Any]], last: bool
) -> list[dict[str, Any]]:
    path = []
    at: int | None = node
    while at is not None and expanded[at]["action"] is not None:
        path.append(expanded[at]["action"])
        at = expanded[at]["parent_id"]
    actions = path[::-1]
    key = f"reach(n{node})"
    cg = [{"stream": "reach", "inputs": [f"n{node}"], "outputs": ["#o0"], "key": key}]
    ok = last
    out: list[dict[str, Any]] = [
        {
            "kind": "skeleton_found",
            "skeleton_id": sid,
            "node_id": node,
            "actions": actions,
            "cg": cg,
        },
        {"kind": "refinement_started", "skeleton_id": sid},
        {
            "kind": "stream_evaluated",
            "skeleton_id": sid,
            "stream": "reach",
            "cg_key": key,
            "inputs": [node],
            "outputs": [[1.0]] if ok else None,
            "error": None if ok else "unreachable",
        },
    ]
    if ok:
        out.append({"kind": "solved", "skeleton_id": sid, "actions": actions})
    else:
        out.append(
            {
                "kind": "refinement_failed",
                "skeleton_id": sid,
                "action_index": len(actions) - 1,
                "action": actions[-1],
            }
        )
    return out


def store_synthetic_run(db_path: Path, n_nodes: int = 20000) -> int:
    """A finished run with a stored ``n_nodes``-node tree (``synthetic_tree_events``) and the
    Φ of its stream evaluations, on a generated problem, written with the db/queries.py
    functions; returns its id."""
    from lazytamp.db import Database, queries
    from lazytamp.domains.registry import get_domain
    from lazytamp.server.models import SolverConfig

    doc = get_domain("pickplace2d").generate("growing", "test", 1, 0)[0].model_dump(mode="json")
    db = Database(db_path)
    try:
        with db.write() as conn:
            problem = queries.insert_problem(conn, doc)
            queries.create_batch(conn, [(problem, SolverConfig().model_dump_json(), 0)], 60.0)
            claimed = queries.claim_next_run(conn)
            assert claimed is not None
            events = synthetic_tree_events(n_nodes)
            queries.insert_events(conn, claimed.id, 0, events)
            evaluated = [e for e in events if e["kind"] == "stream_evaluated"]
            queries.upsert_phi_run(
                conn,
                claimed.id,
                [(e["cg_key"], 1, int(e["outputs"] is not None)) for e in evaluated],
            )
            queries.finish_run(
                conn, claimed.id, status="solved", message=f"synthetic {n_nodes}-node tree"
            )
        return claimed.id
    finally:
        db.close()


# ---------------------------------------------------------------- the browser


def _repository_on_path() -> None:
    """Run as a script, only bench/ is on sys.path; bench.server and tests.browser need the root."""
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))


@contextmanager
def chromium() -> Iterator[Any]:
    """Headless Debian Chromium with the launch flags of the browser tests."""
    from playwright.sync_api import sync_playwright

    _repository_on_path()
    from tests.browser import LAUNCH_ARGS

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
        try:
            yield browser
        finally:
            browser.close()


@contextmanager
def fresh_page(browser: Any, url: str) -> Iterator[Any]:
    """A page in a new context (an empty cache) that may reach only ``url``."""
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    context.route(
        "**/*",
        lambda route: route.continue_() if route.request.url.startswith(url) else route.abort(),
    )
    try:
        yield context.new_page()
    finally:
        context.close()


def open_workbench(page: Any, url: str) -> float:
    """Navigate to ``/``; the seconds until the page says it is ready and the problems table shows."""
    t0 = time.perf_counter()
    page.goto(url + "/")
    page.wait_for_function("document.body.dataset.ready === 'true'", timeout=30000)
    page.wait_for_selector("[data-testid=problems-table]", state="visible", timeout=30000)
    return time.perf_counter() - t0


def emit(page: Any, topic: str, value: Any) -> None:
    """``emit(topic, value)`` of the page's state module (the page's own bus)."""
    page.evaluate(
        "([src, topic, value]) => import(src).then((m) => m.emit(topic, value))",
        [STATE_JS, topic, value],
    )


_TREE_RENDER_JS = """([src, run]) => import(src).then((m) => new Promise((resolve) => {
  const sel = `[data-testid=tree-ready][data-run="${run}"]`;
  const t0 = performance.now();
  const done = () => resolve((performance.now() - t0) / 1000);
  new MutationObserver((_, obs) => {
    if (document.querySelector(sel)) { obs.disconnect(); done(); }
  }).observe(document.body, { subtree: true, childList: true, attributes: true });
  m.emit("tab", "tree");
  m.emit("run", run);
  if (document.querySelector(sel)) done();
}))"""


def tree_first_render(page: Any, run: int) -> float:
    """Seconds from selecting ``run`` with the tree tab open to its first level on the page."""
    return float(page.evaluate(_TREE_RENDER_JS, [STATE_JS, run]))


# ---------------------------------------------------------------- the measurements


def median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[int(q * (len(ordered) - 1))]


def measure_page(browser: Any, url: str, trials: int) -> dict[str, Any]:
    times = []
    for _ in range(trials):
        with fresh_page(browser, url) as page:
            times.append(open_workbench(page, url))
    return {"page_usable_s": median(times), "page_usable_trials_s": times}


def measure_tree(browser: Any, url: str, run: int, trials: int) -> dict[str, Any]:
    times = []
    for _ in range(trials):
        with fresh_page(browser, url) as page:
            open_workbench(page, url)
            times.append(tree_first_render(page, run))
    return {"tree_first_render_s": median(times), "tree_first_render_trials_s": times}


def measure_events(browser: Any, url: str, seconds: float) -> dict[str, Any]:
    """Event-to-DOM latency of the run view while a Clutter run streams (module docstring)."""
    with httpx.Client(base_url=url, timeout=120) as c:
        r = c.post(
            "/problems/generate",
            json={"family": "clutter", "split": "test", "count": 1, "seed": 0},
        )
        r.raise_for_status()
        (problem,) = r.json()["ids"]
        # the one worker first runs a short warm-up, so the measured run waits in the queue
        c.post("/runs", json={"problem": problem, "time_limit": 3.0}).raise_for_status()
        reply = c.post("/runs", json={"problem": problem, "time_limit": seconds + 5}).json()
        (run,) = reply["runs"]
        with fresh_page(browser, url) as page:
            open_workbench(page, url)
            emit(page, "tab", "run")
            emit(page, "run", run)
            deadline = time.monotonic() + 60
            while c.get(f"/runs/{run}").json()["status"] == "queued":
                if time.monotonic() > deadline:
                    raise RuntimeError(f"run {run} did not start")
                time.sleep(0.1)
            page.wait_for_timeout(int(seconds * 1000))  # let it stream
            latencies = page.evaluate(
                "() => (window.lazytampMetrics && window.lazytampMetrics.eventLatencies) || null"
            )
        c.post(f"/runs/{run}/cancel")
        status = c.get(f"/runs/{run}").json()
        for _ in range(100):  # the worker stops it at its next cancel check
            if status["status"] != "running":
                break
            time.sleep(0.1)
            status = c.get(f"/runs/{run}").json()
    out: dict[str, Any] = {"event_run": run, "event_run_status": status["status"]}
    if latencies is None:
        out["event_to_dom_note"] = "the run view set no window.lazytampMetrics.eventLatencies"
        return out
    ms = [1000 * float(x) for x in latencies]
    out.update(
        event_to_dom_events=len(ms),
        event_to_dom_median_ms=median(ms),
        event_to_dom_p90_ms=percentile(ms, 0.9),
    )
    return out


def report(out: dict[str, Any]) -> None:
    for name, (op, target) in TARGETS.items():
        value = out.get(name)
        shown = "not measured" if value is None else f"{value:.3f}"
        ok = "" if value is None else (" ok" if value <= target else " MISSED")
        print(f"{name:26s} {shown:>14s}   target {op} {target:g}{ok}")
    if "event_to_dom_note" in out:
        print(f"  ({out['event_to_dom_note']})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="write the figures here")
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--nodes", type=int, default=20000, help="nodes of the stored tree")
    ap.add_argument("--stream-seconds", type=float, default=10.0)
    ap.add_argument("--problems", type=int, default=20, help="problems in the table")
    args = ap.parse_args(argv)
    _repository_on_path()
    from bench.server import serve

    out: dict[str, Any] = {"trials": args.trials, "nodes": args.nodes}
    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "workbench.db"
        t0 = time.perf_counter()
        tree_run = store_synthetic_run(db, args.nodes)
        out["tree_store_s"] = time.perf_counter() - t0
        with serve(db, 1) as url, chromium() as browser:
            httpx.post(
                url + "/problems/generate",
                json={"family": "growing", "split": "test", "count": args.problems},
                timeout=120,
            ).raise_for_status()
            out.update(measure_page(browser, url, args.trials))
            out.update(measure_tree(browser, url, tree_run, args.trials))
            out.update(measure_events(browser, url, args.stream_seconds))
    out["targets"] = {k: f"{op} {v:g}" for k, (op, v) in TARGETS.items()}
    report(out)
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
