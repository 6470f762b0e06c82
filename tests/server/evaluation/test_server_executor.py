"""``lazytamp evaluate --executor server``: the same small evaluation as the local executor,
its runs queued on a live server (they land in its store), the same solved set for the same
seeds, every solved plan replayed here; a checkpoint file uploaded once; an unreachable server
refused with a message."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import httpx

from lazytamp.server.cli import main
from lazytamp.server.evaluation.server_executor import ServerExecutor
from tests.server.conftest import free_port, live_server

DEFAULT_MODEL = Path(__file__).resolve().parents[3] / "planner" / "policy" / "models" / "default.pt"


def _evaluate(out: Path, *extra: str) -> int:
    argv = ["evaluate", "--families", "growing", "bottleneck", "--count", "2"]
    argv += ["--configs", "lazy-hadd", "--seeds", "0", "1", "--time-limit", "20"]
    return main([*argv, "--workers", "2", "--out", str(out), "--quiet", *extra])


def _outcomes(out: Path) -> dict[tuple[str, str, str], tuple[str, str]]:
    rows = csv.DictReader(io.StringIO((out / "results.csv").read_text()))
    return {(r["problem"], r["config"], r["seed"]): (r["status"], r["validated"]) for r in rows}


def test_server_runs_match_local_runs_and_land_in_the_store(tmp_path, make_config, capsys):
    assert _evaluate(tmp_path / "local") == 0
    with live_server(make_config()) as url:
        assert _evaluate(tmp_path / "server", "--executor", "server", "--address", url) == 0
        stored = httpx.get(f"{url}/runs", params={"limit": 100}, timeout=30).json()
    local, remote = _outcomes(tmp_path / "local"), _outcomes(tmp_path / "server")
    assert len(local) == 8 and remote.keys() == local.keys()
    assert remote == local  # same status and replay verdict for every run
    assert any(status == "solved" for status, _ in remote.values())
    assert all(v == "true" for s, v in remote.values() if s == "solved")
    assert stored["total"] == 8  # each run went through the server
    assert len(list((tmp_path / "server" / "plans").rglob("*.json"))) == sum(
        s == "solved" for s, _ in remote.values()
    )
    report = (tmp_path / "server" / "report.md").read_text()
    assert "8 runs" in report


def test_a_checkpoint_file_is_uploaded_once(make_config):
    with live_server(make_config()) as url:
        first = ServerExecutor(address=url)
        name = first._model(str(DEFAULT_MODEL))
        second = ServerExecutor(address=url)  # a rerun finds it by its content
        assert second._model(str(DEFAULT_MODEL)) == name
        models = httpx.get(f"{url}/models", timeout=30).json()["models"]
        assert [m["name"] for m in models].count(name) == 1
        first.client.close()
        second.client.close()


def test_an_unreachable_server_is_refused_naming_it(tmp_path, capsys):
    url = f"http://127.0.0.1:{free_port()}"
    assert _evaluate(tmp_path / "eval", "--executor", "server", "--address", url) == 2
    err = capsys.readouterr().err
    assert "--executor server" in err and url in err
