"""``lazytamp view PROBLEM.json``: prints the 3D view's address, serves the problem's scene
there until interrupted, and exits 0; a bad file exits 2 naming it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from urllib.parse import urlsplit

import httpx
import pytest

from lazytamp.web.view.server import requested_view

pytest.importorskip("viser")

REPO = Path(__file__).resolve().parents[3]
EXAMPLE = REPO / "examples" / "pickplace2d.json"


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "lazytamp.server.cli", *args]


def test_it_prints_the_url_serves_it_and_stops(tmp_path: Path):
    proc = subprocess.Popen(
        cli("view", str(EXAMPLE)),
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ),
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline().strip()
        assert line.startswith("3D view: http://127.0.0.1:"), line
        url = line.removeprefix("3D view: ")
        base, _, websocket = url.partition("?websocket=")
        assert requested_view(urlsplit(websocket).path) == ("problem", 1)
        assert httpx.get(base, timeout=10).status_code == 200
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err[-2000:]


def test_a_bad_file_exits_2_naming_it(tmp_path: Path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"domain": "pickplace2d", "scene": {}, "goal": [["nope"]]}))
    out = subprocess.run(
        cli("view", str(bad)), cwd=REPO, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 2 and str(bad) in out.stderr
    missing = subprocess.run(
        cli("view", str(tmp_path / "none.json")),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert missing.returncode == 2 and "none.json" in missing.stderr


def test_with_a_plan_it_offers_its_playback(tmp_path: Path, clutter_run):
    problem, plan = tmp_path / "problem.json", tmp_path / "plan.json"
    problem.write_text(json.dumps(clutter_run.checked.document.model_dump(mode="json")))
    plan.write_text(json.dumps({"status": "solved", "solution": clutter_run.solution}))
    proc = subprocess.Popen(
        cli("view", str(problem), str(plan)),
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().startswith("3D view: http://127.0.0.1:")
        n = len(clutter_run.solution["actions"])
        assert (
            proc.stdout.readline().strip() == f"plan: {n} actions, played back in the view's panel"
        )
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err[-2000:]
    bad = tmp_path / "bad_plan.json"
    bad.write_text(json.dumps({"actions": [{"name": "fly"}]}))
    out = subprocess.run(
        cli("view", str(problem), str(bad)), cwd=REPO, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 2 and "bad_plan.json" in out.stderr and "actions" in out.stderr
