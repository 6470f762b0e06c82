"""A run's 3D view as one self-contained HTML file that replays offline.

viser's scene serializer records every scene message sent after it starts (with sleeps between
them for time); ``as_html`` wraps the recording and viser's bundled web client into a single
page with no outside resource.  A recording draws the problem's scene and, when the live view
module is installed, replays the run's stored events through it: the events are fed in order
and the view drawn once per ``FRAME`` seconds of the run's own clock (the events' ``t``), each
frame followed by a sleep of that length, so the file plays at the run's pace.  It is made on
a private viser server of its own (port 0, 127.0.0.1), so no open tab sees it being made.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

from lazytamp.domains.hooks import Drawing
from lazytamp.domains.registry import (
    CheckedDocument,
    DomainPlugin,
    UnsupportedHook,
    load_document,
)
from lazytamp.web.view.scene import build_scene
from lazytamp.web.view.server import SceneSource

PAGE = 20_000  # stored events read at a time

FRAME = 0.05  # s of run time per recorded frame
MAX_SLEEP = 1.0  # s: a longer quiet stretch of the run plays as this long


def record_html(
    drawing: Drawing,
    events: Iterable[dict[str, Any]] = (),
    plugin: DomainPlugin[Any] | None = None,
    checked: CheckedDocument[Any] | None = None,
) -> str:
    """The HTML page replaying ``drawing`` and, through the live view, ``events``."""
    import viser

    from lazytamp.web.view.server import camera_pose, live_view_factory, quiet

    with quiet():
        server = viser.ViserServer(host="127.0.0.1", port=0, label="lazytamp recording")
    try:
        serializer = server.get_scene_serializer()
        build_scene(server, drawing)
        pose = camera_pose(drawing)
        if pose is not None:
            server.initial_camera.position, server.initial_camera.look_at = pose
        factory = live_view_factory()
        if factory is not None and plugin is not None and checked is not None:
            live = factory(server.scene, server.gui, drawing, plugin, checked)
            for pause, frame in frames(events):
                live.feed(frame)
                live.flush()
                serializer.insert_sleep(pause)
        return serializer.as_html()
    finally:
        with quiet():
            server.stop()


class NotRecordable(ValueError):
    """The run exists but has nothing to draw (its domain offers no drawing)."""


def record_run(source: SceneSource, run_id: int) -> str | None:
    """The recording of run ``run_id`` (None when there is no such run); ``NotRecordable``
    when its domain draws nothing."""
    problem_id = source.run_problem(run_id)
    document = None if problem_id is None else source.problem(problem_id)
    if document is None:
        return None
    checked, plugin = load_document(document)
    try:
        drawing = plugin.draw(checked)
    except UnsupportedHook as exc:
        raise NotRecordable(str(exc)) from exc
    return record_html(drawing, stored_events(source, run_id), plugin, checked)


def stored_events(source: SceneSource, run_id: int) -> Iterator[dict[str, Any]]:
    """Every stored event of the run, oldest first, read a page at a time."""
    since = 0
    while True:
        rows = source.events(run_id, since, PAGE)
        yield from rows
        if len(rows) < PAGE:
            return
        since = int(rows[-1]["seq"]) + 1


def frames(events: Iterable[dict[str, Any]]) -> Iterator[tuple[float, list[dict[str, Any]]]]:
    """``events`` cut into frames of ``FRAME`` seconds of their ``t``: (the pause until the
    next frame, at most ``MAX_SLEEP``; the frame's events)."""
    frame: list[dict[str, Any]] = []
    start: float | None = None
    for event in events:
        t = float(event.get("t") or 0.0)
        if start is None:
            start = t
        if t - start >= FRAME and frame:
            yield min(t - start, MAX_SLEEP), frame
            frame, start = [], t
        frame.append(event)
    if frame:
        yield FRAME, frame
