"""The event hub's listeners (server/sse.py): told the run id of each publication and end, in
the publishing thread, after the store; a failing listener does not stop the events."""

from __future__ import annotations

import asyncio

from lazytamp.server.sse import EventHub


def test_listeners_hear_each_publication_and_end_by_run():
    hub = EventHub()
    heard: list[int] = []
    hub.add_listener(heard.append)
    hub.publish(3, [(0, "probe", "{}"), (1, "probe", "{}")])
    hub.publish(4, [])  # nothing stored: nothing to announce
    hub.end(5, "solved")
    assert heard == [3, 5]
    hub.remove_listener(heard.append)  # a bound method equal to the one added
    hub.publish(3, [(2, "probe", "{}")])
    assert heard == [3, 5]


def test_a_removed_listener_hears_nothing_more():
    hub = EventHub()
    heard: list[int] = []

    def listener(run_id: int) -> None:
        heard.append(run_id)

    hub.add_listener(listener)
    hub.publish(1, [(0, "probe", "{}")])
    hub.remove_listener(listener)
    hub.publish(1, [(1, "probe", "{}")])
    assert heard == [1]


def test_a_failing_listener_does_not_stop_the_subscribers(caplog):
    hub = EventHub()

    def broken(run_id: int) -> None:
        raise RuntimeError("boom")

    heard: list[int] = []
    hub.add_listener(broken)
    hub.add_listener(heard.append)

    loop = asyncio.new_event_loop()  # not run: the subscription only queues its wake-up
    try:
        sub = hub.subscribe(9, loop)
        hub.publish(9, [(0, "probe", '{"x": 1}')])
        batches, _, _ = sub.take()
        sub.close()
    finally:
        loop.close()
    frames = [f for b in batches for _, f in b]
    assert len(frames) == 1 and b"probe" in frames[0]
    assert heard == [9] and "event listener failed" in caplog.text
