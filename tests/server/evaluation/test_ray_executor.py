"""The ``ray`` executor: the same small evaluation on a private two-CPU Ray cluster (token
authentication on, inside a private network namespace: tests/ray_namespace.py) as with the
local executor gives the same rows for the same seeds; a rerun does nothing new; the local
executor never imports Ray; a Ray cluster that is missing is a clear error."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lazytamp.server.cli import main
from tests.ray_namespace import require_namespace, run_in_cluster

FAMILIES = ["growing", "bottleneck"]  # one small family of each 2-D domain
CONFIGS = ["lazy-hadd", '{"n_max": 2, "heuristic_costs": "unit"}']
# what the same seed must reproduce on any executor (times differ)
SAME = ("status", "size", "expansions", "skeletons", "stream_evaluations", "validated")


def _args(out: Path, *extra: str) -> list[str]:
    return [
        "evaluate",
        "--families",
        *FAMILIES,
        "--count",
        "2",
        "--configs",
        *CONFIGS,
        "--seeds",
        "0",
        "1",
        "--time-limit",
        "20",
        "--out",
        str(out),
        "--quiet",
        *extra,
    ]


def _rows(out: Path) -> dict[tuple[str, ...], dict[str, str]]:
    rows = csv.DictReader(io.StringIO((out / "results.csv").read_text()))
    return {(r["family"], r["problem"], r["config"], r["seed"]): r for r in rows}


def drive() -> None:
    """In the namespace: the evaluation with ``--executor ray`` twice (the second a rerun)."""
    out = Path(sys.argv[1])
    found = {}
    for name in ("first", "rerun"):
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            code = main(_args(out, "--executor", "ray", "--address", os.environ["RAY_ADDRESS"]))
        found[name] = {"code": code, "stdout": printed.getvalue()}
    Path(os.environ["RESULT"]).write_text(json.dumps(found))


@pytest.mark.slow
@pytest.mark.timeout(420)
def test_ray_gives_the_local_executors_rows_for_the_same_seeds(tmp_path):
    require_namespace()
    ray_out = tmp_path / "ray"
    found = run_in_cluster(
        [sys.executable, "-m", "tests.server.evaluation.test_ray_executor", str(ray_out)],
        tmp_path,
    )
    assert found["first"]["code"] == 0, found
    assert "16 runs: 0 done already, 16 to do" in found["first"]["stdout"]
    assert found["rerun"]["code"] == 0 and "16 done already, 0 to do" in found["rerun"]["stdout"]
    local_out = tmp_path / "local"
    assert main([*_args(local_out), "--workers", "2"]) == 0
    ray_rows, local_rows = _rows(ray_out), _rows(local_out)
    assert len(local_rows) == 16 and set(ray_rows) == set(local_rows)
    solved = {k for k, r in local_rows.items() if r["status"] == "solved"}
    assert solved and solved == {k for k, r in ray_rows.items() if r["status"] == "solved"}
    for key, row in local_rows.items():
        assert {c: ray_rows[key][c] for c in SAME} == {c: row[c] for c in SAME}, key
    # the plans of the solved runs came back from the cluster and were written here
    for family, problem, config, seed in solved:
        assert (ray_out / "plans" / family / f"{problem}.{config}.{seed}.json").is_file()
    assert (ray_out / "report.md").is_file()


def test_the_local_executor_needs_no_ray(tmp_path):
    """A local evaluation does not import ray (the extra is optional)."""
    code = (
        "import sys; from lazytamp.server.cli import main;"
        f" code = main({_args(tmp_path / 'out')!r} + ['--count', '1', '--seeds', '0']);"
        " assert code == 0, code; assert 'ray' not in sys.modules, 'ray was imported';"
        " print('ok')"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "ok" in proc.stdout, proc.stderr[-3000:]


def test_ray_options_are_checked(tmp_path, capsys, monkeypatch):
    assert main([*_args(tmp_path / "a"), "--address", "127.0.0.1:1"]) == 2
    assert "--address names a Ray cluster" in capsys.readouterr().err
    # Ray missing: the executor says how to install it, exit 2, no traceback
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    assert main([*_args(tmp_path / "b"), "--executor", "ray"]) == 2
    assert "pip install 'lazytamp[ray]'" in capsys.readouterr().err


if __name__ == "__main__":
    drive()
