"""The worker's event batcher (server/worker.py): order, batching latency, bounded backlog."""

from __future__ import annotations

import threading
import time

from lazytamp.planner.events import FeasibilityUpdated, NodeExpanded, row_to_dict
from lazytamp.server.worker import EventBatcher


def _dicts(rows: list) -> list[dict]:
    """A batch as the server reads it: rows (kind, values) decoded, dicts as they are."""
    return [r if isinstance(r, dict) else row_to_dict(r) for r in rows]


def _node(i: int) -> NodeExpanded:
    return NodeExpanded(node_id=i, parent_id=None, action=None, depth=0, priority=1.0, children=0)


def test_events_arrive_in_order_in_batches_within_the_interval():
    got: list[tuple[float, list[dict]]] = []
    b = EventBatcher(
        lambda m: got.append((time.time(), _dicts(m[2]))), run_id=7, interval=0.02, max_batch=100
    )
    for i in range(250):
        b(_node(i))
    time.sleep(0.1)
    b(_node(250))
    time.sleep(0.1)
    b.close()
    events = [e for _, batch in got for e in batch]
    assert [e["node_id"] for e in events] == list(range(251))
    assert all(e["kind"] == "node_expanded" for e in events)
    assert max(len(batch) for _, batch in got) <= 400 and len(got) >= 2
    last_arrival, last_batch = got[-1]
    assert last_batch[-1]["node_id"] == 250 and last_arrival - last_batch[-1]["t"] < 0.08


def test_a_stalled_server_bounds_the_backlog_and_reports_what_was_dropped():
    gate = threading.Event()
    got: list[list[dict]] = []

    def send(message):
        gate.wait()  # the server reads nothing until the gate opens
        got.append(_dicts(message[2]))

    b = EventBatcher(send, run_id=1, interval=0.001, max_batch=10, max_pending=50)
    for i in range(500):
        b(FeasibilityUpdated(cg_key=f"k{i}", attempts=1, successes=0))
    time.sleep(0.05)
    gate.set()
    b.close()
    events = [e for batch in got for e in batch]
    dropped = [e for e in events if e["kind"] == "events_dropped"]
    kept = [e for e in events if e["kind"] == "feasibility_updated"]
    assert dropped and sum(d["count"] for d in dropped) == b.dropped == 500 - len(kept)
    assert dropped[0]["kinds"] == {"feasibility_updated": dropped[0]["count"]}
    assert len(kept) <= 50 + 10 * 4 + 10  # the backlog bound, plus the batch being sent
    assert [int(e["cg_key"][1:]) for e in kept] == sorted(int(e["cg_key"][1:]) for e in kept)


def _rate_limited(got: list[list[dict]]) -> EventBatcher:
    """A batcher of 1000 events/s after a burst of 200, its batches decoded into ``got``."""
    return EventBatcher(
        lambda m: got.append(_dicts(m[2])),
        run_id=1,
        interval=0.01,
        max_batch=100,
        rate=1000.0,
        burst=200.0,
    )


def test_a_flood_is_thinned_to_the_rate_after_the_burst():
    got: list[list[dict]] = []
    b = _rate_limited(got)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 0.2:
        b(FeasibilityUpdated(cg_key="k", attempts=1, successes=0))
    b.close()
    events = [e for batch in got for e in batch]
    kept = sum(1 for e in events if e["kind"] == "feasibility_updated")
    assert 200 <= kept <= 200 + 1000 * 0.3  # the burst, then about rate x duration
    assert sum(e["count"] for e in events if e["kind"] == "events_dropped") == b.dropped > 0


def _read_all(conn) -> list[dict]:
    """Every event the batcher wrote to the pipe, decoded as the scheduler decodes them."""
    out: list[dict] = []
    while conn.poll(1.0):
        message = conn.recv()
        if message[0] == "end":
            break
        assert message[0] == "events" and message[1] == 3
        out.extend(_dicts(message[2]))
    return out


def test_planner_thread_writes_frames_to_the_pipe_and_unpicklable_values_are_rendered():
    import multiprocessing

    import numpy as np

    from lazytamp.planner.events import StreamEvaluated

    server, worker = multiprocessing.Pipe()
    sent_by_callable: list = []
    b = EventBatcher(sent_by_callable.append, run_id=3, interval=0.02, max_batch=50, conn=worker)
    for i in range(120):
        b(_node(i))
    q = np.array([1.0, 2.0])
    b(StreamEvaluated(skeleton_id=0, stream="s", cg_key="s()", inputs=(q,), outputs=((3,),)))
    b.flush()
    b(StreamEvaluated(skeleton_id=0, stream="s", cg_key="s()", inputs=(lambda: 0,), outputs=None))
    b.close()
    worker.send(("end",))  # the connection still works after the batcher is gone
    events = _read_all(server)
    assert not sent_by_callable  # everything went through the pipe directly
    assert [e["node_id"] for e in events[:120]] == list(range(120))
    assert events[120]["inputs"] == [[1.0, 2.0]] and events[120]["outputs"] == [[3]]
    assert isinstance(events[121]["inputs"][0], str) and "lambda" in events[121]["inputs"][0]
    assert b.sent == 122 and b.deferred == 0


def test_a_full_pipe_does_not_block_the_planner_and_keeps_order():
    import multiprocessing

    from lazytamp.planner.events import StreamEvaluated

    server, worker = multiprocessing.Pipe()
    big = tuple(range(4000))  # ~12 kB a pickled event: 300 of them overfill the socket buffer
    b = EventBatcher(lambda m: None, run_id=3, interval=0.001, max_batch=5, conn=worker)
    t0 = time.perf_counter()
    for i in range(300):
        b(StreamEvaluated(skeleton_id=i, stream="s", cg_key="k", inputs=big, outputs=None))
    emitting = time.perf_counter() - t0
    assert emitting < 2.0  # nobody reads yet: a blocking write would hang here
    got: list[dict] = []
    reader = threading.Thread(target=lambda: got.extend(_read_all(server)))
    reader.start()
    b.close()
    worker.send(("end",))
    reader.join(10)
    assert [e["skeleton_id"] for e in got] == list(range(300))
    assert all(len(e["inputs"]) == 4000 for e in got) and b.sent == 300 and b.dropped == 0
    assert b.deferred > 0  # the sender thread finished what the full pipe did not take


def test_the_bounds_never_drop_the_events_the_tree_is_built_from():
    got: list[list[dict]] = []
    b = _rate_limited(got)
    t0 = time.monotonic()
    n = 0
    while time.monotonic() - t0 < 0.2:
        b(_node(n))
        for _ in range(5):
            b(FeasibilityUpdated(cg_key="k", attempts=1, successes=0))
        n += 1
    b.close()
    events = [e for batch in got for e in batch]
    assert [e["node_id"] for e in events if e["kind"] == "node_expanded"] == list(range(n))
    assert b.dropped > 0 and n > 300  # the flood was thinned, its tree kept whole
