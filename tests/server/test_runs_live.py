"""End to end against a real uvicorn server with worker processes: batches, events, search
trees, Φ, cancels, crashes, deadlines, concurrent clients, warm starts, reused and forkserver
workers.

Small pickplace2d problems (well under a second each), short time limits, 2 workers.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import httpx
import pytest

from lazytamp.domains.pickplace2d.scene import check_plan, validate_scene
from tests.server.conftest import live_server, wait_runs

pytestmark = pytest.mark.timeout(180)


def generate(c: httpx.Client, count: int, seed: int = 0) -> list[int]:
    r = c.post(
        "/problems/generate",
        json={"family": "growing", "split": "train", "count": count, "seed": seed},
    )
    assert r.status_code == 201, r.text
    return r.json()["ids"]


def impossible_problem(c: httpx.Client) -> int:
    """A pickplace2d problem no plan solves (the goal region is narrower than the block): LAZY
    keeps searching and refining until its deadline, so the run is reliably long."""
    doc = {
        "domain": "pickplace2d",
        "name": "too-narrow",
        "scene": {
            "regions": [
                {"name": "start", "lo": 0.0, "hi": 2.4},
                {"name": "red", "lo": 3.0, "hi": 3.05},
            ],
            "blocks": [
                {"name": "b1", "x": 1.0, "width": 0.15, "height": 0.2},
                {"name": "b2", "x": 1.6, "width": 0.15, "height": 0.2},
            ],
            "gripper": {"x": 2.7, "z": 1.0, "x_min": -0.5, "x_max": 6.0},
            "travel_height": 1.0,
        },
        "goal": [["on", "b1", "red"]],
    }
    r = c.post("/problems", json=doc)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def sse_events(url: str, run_id: int, since: int = 0, timeout: float = 60) -> list[tuple]:
    """Follow a run's event stream to its end: [(seq, kind, data)], the last one ('end')."""
    out = []
    with httpx.stream(
        "GET", f"{url}/runs/{run_id}/events", params={"since": since}, timeout=timeout
    ) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        seq = kind = None
        for line in r.iter_lines():
            if line.startswith("id: "):
                seq = int(line[4:])
            elif line.startswith("event: "):
                kind = line[7:]
            elif line.startswith("data: "):
                out.append((seq, kind, json.loads(line[6:])))
                if kind == "end":
                    return out
                seq = kind = None
    raise AssertionError("stream closed without an end event")


@pytest.fixture
def server(make_config):
    with live_server(make_config(workers=2)) as url, httpx.Client(base_url=url, timeout=30) as c:
        yield url, c


def test_batch_of_20_events_tree_phi_and_plans(server):
    url, c = server
    ids = generate(c, 10)
    r = c.post("/runs", json={"problems": ids, "configs": [{}], "seeds": [0, 1], "time_limit": 20})
    assert r.status_code == 201, r.text
    batch, runs = r.json()["batch"], r.json()["runs"]
    assert len(runs) == 20 and len(set(runs)) == 20

    followed = runs[-1]  # still queued when we subscribe: everything arrives live
    events = sse_events(url, followed)
    assert events[-1][1] == "end"
    seqs = [s for s, _, _ in events[:-1]]
    assert seqs == list(range(len(seqs))) and len(seqs) > 0
    kinds = {k for _, k, _ in events}
    assert {"node_expanded", "skeleton_found", "stream_evaluated"} <= kinds

    done = wait_runs(c, runs, timeout=120)
    solved = [x for x in done if x["status"] == "solved"]
    assert len(solved) >= 16, [(x["id"], x["status"], x["message"]) for x in done]
    for run in solved:
        doc = c.get(f"/problems/{run['problem_id']}").json()["document"]
        plan = run["plan"]
        assert plan["plan"] and plan["violations"] == []
        steps = [(a["action"], a["values"]) for a in plan["plan"]]
        assert check_plan(validate_scene(doc["scene"]), doc["goal"], steps) == []
        assert run["stats"]["expansions"] > 0 and run["planner_seconds"] > 0
        assert 0 < run["stats"]["planner_cpu_seconds"] <= run["planner_seconds"] + 0.05

    final = c.get(f"/runs/{followed}").json()
    assert events[-1][2]["status"] == final["status"]
    # a replay from a sequence number gives the same stored events
    replay = sse_events(url, followed, since=3)
    assert [s for s, _, _ in replay[:-1]] == seqs[3:]

    tree = c.get(f"/runs/{followed}/tree").json()
    assert tree["total"] > 0
    nodes = {n["node_id"]: n for n in tree["nodes"]}
    roots = [n for n in nodes.values() if n["parent_id"] is None and n["depth"] == 0]
    assert len(roots) == 1
    if final["status"] == "solved":
        assert any(n["status"] == "refined" for n in nodes.values())
    nested = c.get(f"/runs/{followed}/tree", params={"format": "nested", "depth": 2}).json()
    assert nested["roots"][0]["node_id"] == roots[0]["node_id"]
    assert all(k["depth"] == 1 for k in nested["roots"][0]["children_nodes"])

    phi = c.get(f"/runs/{followed}/feasibility").json()
    assert phi["total"] > 0
    assert all(0 <= row["successes"] <= row["attempts"] for row in phi["rows"])
    n_eval = sum(1 for _, k, _ in events if k == "stream_evaluated")
    assert sum(row["attempts"] for row in phi["rows"]) == n_eval

    summary = c.get(f"/batches/{batch}").json()
    assert summary["finished"] and summary["total"] == 20 and summary["done"] == 20
    assert summary["solved_share"] == len(solved) / 20 and summary["median_seconds"] > 0
    listing = c.get("/runs", params={"batch": batch, "limit": 7, "offset": 14}).json()
    assert listing["total"] == 20 and [x["id"] for x in listing["runs"]] == runs[14:20]


def test_cancel_stops_a_running_run_within_a_second(server):
    url, c = server
    pid = impossible_problem(c)
    run = c.post("/runs", json={"problem": pid, "time_limit": 60}).json()["runs"][0]
    deadline = time.monotonic() + 30
    while (
        c.get(f"/runs/{run}").json()["status"] != "running"
        or not c.get(f"/runs/{run}/tree").json()["total"]
    ):
        assert time.monotonic() < deadline
        time.sleep(0.05)
    t0 = time.monotonic()
    assert c.post(f"/runs/{run}/cancel").json()["status"] == "running"
    while c.get(f"/runs/{run}").json()["status"] == "running":
        time.sleep(0.02)
    elapsed = time.monotonic() - t0
    final = c.get(f"/runs/{run}").json()
    assert final["status"] == "cancelled", final
    assert elapsed < 1.0, (elapsed, final)
    # a queued run is cancelled at once and never starts
    many = c.post("/runs", json={"problem": pid, "seeds": [1, 2, 3], "time_limit": 60}).json()
    last = many["runs"][-1]
    assert c.post(f"/runs/{last}/cancel").json()["status"] == "cancelled"
    for r in many["runs"][:-1]:
        c.post(f"/runs/{r}/cancel")
    done = wait_runs(c, many["runs"], timeout=10)
    assert {x["status"] for x in done} == {"cancelled"}
    assert c.get(f"/runs/{last}").json()["started"] is None


def test_worker_crash_marks_the_run_failed_with_the_reason(server):
    url, c = server
    pid = impossible_problem(c)
    run = c.post("/runs", json={"problem": pid, "time_limit": 60}).json()["runs"][0]
    deadline = time.monotonic() + 30
    worker = None
    while worker is None:
        assert time.monotonic() < deadline
        procs = c.get("/health").json()["scheduler"]["processes"]
        worker = next((p["pid"] for p in procs if p["run"] == run), None)
        time.sleep(0.05)
    time.sleep(0.3)
    os.kill(worker, signal.SIGKILL)
    final = wait_runs(c, [run], timeout=10)[0]
    assert final["status"] == "failed" and "SIGKILL" in final["message"], final
    # the pool replaces the dead process: the next run still runs
    ok = generate(c, 1, seed=5)[0]
    nxt = c.post("/runs", json={"problem": ok, "time_limit": 20}).json()["runs"][0]
    assert wait_runs(c, [nxt], timeout=60)[0]["status"] == "solved"


def test_time_limit_is_the_runs_deadline(server):
    url, c = server
    pid = impossible_problem(c)
    run = c.post("/runs", json={"problem": pid, "time_limit": 1.0}).json()["runs"][0]
    final = wait_runs(c, [run], timeout=30)[0]
    assert final["status"] == "failed" and final["result_status"] == "deadline", final
    assert 0.9 < final["planner_seconds"] < 2.5


def test_four_clients_submit_at_once(server):
    url, c = server
    ids = generate(c, 5, seed=3)
    results: list[dict] = []
    errors: list[str] = []

    def submit(k: int) -> None:
        try:
            with httpx.Client(base_url=url, timeout=30) as own:
                r = own.post(
                    "/runs",
                    json={
                        "problems": ids,
                        "seeds": [k],
                        "time_limit": 20,
                        "configs": [{"record_events": k % 2 == 0}],
                    },
                )
                assert r.status_code == 201, r.text
                results.append(r.json())
        except Exception as exc:  # reported below
            errors.append(repr(exc))

    threads = [threading.Thread(target=submit, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(results) == 4
    all_runs = [r for res in results for r in res["runs"]]
    assert len(all_runs) == 20 and len(set(all_runs)) == 20
    assert len({res["batch"] for res in results}) == 4
    done = wait_runs(c, all_runs, timeout=120)
    assert all(x["status"] in ("solved", "failed") for x in done)
    for res in results:
        s = c.get(f"/batches/{res['batch']}").json()
        assert s["total"] == 5 and s["finished"]
    assert c.get("/runs", params={"limit": 1000}).json()["total"] >= 20


def test_warm_start_from_the_scenes_phi(server):
    url, c = server
    pid = generate(c, 1, seed=11)[0]
    scene = c.get(f"/problems/{pid}").json()["scene_key"]
    first = c.post("/runs", json={"problem": pid, "time_limit": 20}).json()["runs"][0]
    wait_runs(c, [first])
    own = {
        r["key"]: (r["attempts"], r["successes"])
        for r in c.get(f"/runs/{first}/feasibility").json()["rows"]
    }
    agg = {
        r["key"]: (r["attempts"], r["successes"])
        for r in c.get(f"/scenes/{scene}/feasibility").json()["rows"]
    }
    assert own and agg == own
    warm = c.post(
        "/runs", json={"problem": pid, "config": {"warm_start": True}, "seed": 1, "time_limit": 20}
    ).json()["runs"][0]
    wait_runs(c, [warm])
    rows = {r["key"]: r["attempts"] for r in c.get(f"/runs/{warm}/feasibility").json()["rows"]}
    assert all(rows.get(k, 0) >= a for k, (a, _) in own.items())  # started from the aggregate
    after = {r["key"]: r["attempts"] for r in c.get(f"/scenes/{scene}/feasibility").json()["rows"]}
    assert sum(after.values()) > sum(a for a, _ in own.values())
    # the first run's plan samples went to the scene; the warm run replayed them first
    cold_run, warm_run = c.get(f"/runs/{first}").json(), c.get(f"/runs/{warm}").json()
    assert cold_run["status"] == "solved" and cold_run["stats"]["samples_kept"] > 0
    assert cold_run["stats"]["samples_replayed"] == 0
    assert warm_run["status"] == "solved" and warm_run["stats"]["samples_replayed"] > 0


def test_delete_problem_refused_while_runs_are_active(server):
    url, c = server
    pid = impossible_problem(c)
    run = c.post("/runs", json={"problem": pid, "time_limit": 30}).json()["runs"][0]
    r = c.delete(f"/problems/{pid}")
    assert r.status_code == 409 and "cancel" in r.json()["detail"]
    c.post(f"/runs/{run}/cancel")
    wait_runs(c, [run], timeout=10)
    assert c.delete(f"/problems/{pid}").status_code == 200
    assert c.get(f"/problems/{pid}").status_code == 404
    assert c.get(f"/runs/{run}").status_code == 404


def test_worker_processes_reused_for_several_runs(make_config, tmp_path):
    config = make_config(workers=1, runs_per_process=3, db_path=tmp_path / "reuse.db")
    with live_server(config) as url, httpx.Client(base_url=url, timeout=30) as c:
        ids = generate(c, 3, seed=21)
        runs = c.post("/runs", json={"problems": ids, "seeds": [0, 1], "time_limit": 20}).json()
        done = wait_runs(c, runs["runs"], timeout=90)
    assert [r["status"] for r in done] == ["solved"] * 6
    pids = [r["worker_pid"] for r in done]
    assert all(isinstance(p, int) and p > 0 for p in pids)
    # 6 runs, 3 per process, one worker: two processes did them all, three runs each.
    assert sorted(pids.count(p) for p in set(pids)) == [3, 3]


def test_forkserver_start_method(make_config, tmp_path):
    config = make_config(workers=2, start_method="forkserver", db_path=tmp_path / "fs.db")
    with live_server(config) as url, httpx.Client(base_url=url, timeout=30) as c:
        ids = generate(c, 4, seed=31)
        runs = c.post("/runs", json={"problems": ids, "time_limit": 20}).json()["runs"]
        done = wait_runs(c, runs, timeout=90)
        assert [r["status"] for r in done] == ["solved"] * 4
        assert c.get(f"/runs/{runs[0]}/tree").json()["total"] > 0
