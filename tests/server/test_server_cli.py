"""``lazytamp serve`` from a fresh folder with no arguments but a port, ``submit`` and ``runs``."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from lazytamp.domains.pickplace2d.plugin import PLUGIN
from tests.server.conftest import die_with_parent, free_port, lazytamp, wait_healthy

pytestmark = pytest.mark.timeout(180)


def test_serve_submit_runs(tmp_path):
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    env = {k: v for k, v in os.environ.items() if k != "LAZYTAMP_TOKEN"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "lazytamp.server.cli", "serve", "--port", str(port)],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        preexec_fn=die_with_parent,
    )
    try:
        wait_healthy(url, proc)
        assert (tmp_path / "lazytamp.db").exists()  # the default --db, in the working folder
        docs = [d.model_dump(mode="json") for d in PLUGIN.generate("growing", "test", 2, 4)]
        problems = tmp_path / "problems.json"
        problems.write_text(json.dumps(docs))
        r = lazytamp(
            "submit",
            str(problems),
            "--seeds",
            "0",
            "1",
            "--time-limit",
            "20",
            "--config",
            '{"heuristic": "hadd"}',
            "--server",
            url,
            "--poll",
            "0.1",
        )
        assert r.returncode == 0, r.stderr
        assert "4 runs" in r.stdout and "4/4 solved" in r.stdout, r.stdout + r.stderr

        r = lazytamp("runs", "--server", url)
        assert r.returncode == 0 and "4 of 4 runs" in r.stdout, r.stdout + r.stderr
        r = lazytamp("runs", "1", "--server", url)
        assert r.returncode == 0 and "solved" in r.stdout and "plan" in r.stdout, r.stdout
        assert "1. (pick" in r.stdout
        r = lazytamp("runs", "--json", "--status", "solved", "--server", url)
        assert json.loads(r.stdout)["total"] == 4

        r = lazytamp("submit", "999", "--server", url)
        assert r.returncode == 2 and "unknown problem id(s) 999" in r.stderr
        r = lazytamp("submit", "1", "--config", "{bad", "--server", url)
        assert r.returncode == 2 and "malformed JSON" in r.stderr
        r = lazytamp("submit", "1", "--config", '{"search": "dfs"}', "--server", url)
        assert r.returncode == 2 and "configs[0].search" in r.stderr
        # named configurations by name; an unknown one is refused naming the field
        r = lazytamp(
            "submit", "1", "--config", "search-only", "--config", '{"name": "lazy-hadd-unit"}',
            "--no-wait", "--server", url,
        )  # fmt: skip
        assert r.returncode == 0 and "2 runs" in r.stdout, r.stdout + r.stderr
        r = lazytamp("runs", "--json", "--server", url)
        names = [run["config"]["name"] for run in json.loads(r.stdout)["runs"]]
        assert names[-2:] == ["search-only", "lazy-hadd-unit"]
        r = lazytamp("submit", "1", "--config", "beam2", "--server", url)
        assert r.returncode == 2 and "configs[0].name" in r.stderr and "beam1" in r.stderr
        r = lazytamp("runs", "77", "--server", url)
        assert r.returncode == 1 and "unknown run id 77" in r.stderr
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    assert f"workbench: http://127.0.0.1:{port}/" in out
    assert proc.returncode == 0, out
    assert "Traceback" not in out, out


def test_client_commands_without_a_server():
    port = free_port()
    r = lazytamp("runs", "--server", f"http://127.0.0.1:{port}")
    assert r.returncode == 1 and "cannot reach the server" in r.stderr


def test_serve_refuses_bad_arguments(tmp_path):
    r = lazytamp("serve", "--workers", "0", "--port", str(free_port()), cwd=tmp_path)
    assert r.returncode == 2 and "workers" in r.stderr
    r = lazytamp("serve", "--db", str(tmp_path / "no" / "such" / "x.db"), cwd=tmp_path)
    assert r.returncode == 2 and "does not exist" in r.stderr
    time.sleep(0)
