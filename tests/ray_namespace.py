"""A private Ray cluster for a test: a Ray head (and optionally more nodes) with token
authentication, started inside a private network and PID namespace with only loopback up
(``unshare -n -p -f --mount-proc``), where a driver command runs; when the driver ends the
namespace ends, and with it every Ray process of the cluster.

Ray binds the machine's interface address whatever address it is given, so a cluster outside
such a namespace would be reachable from the network and could meet another test's cluster.
Inside it, the node address is 127.0.0.1 and every port is free.  ``ray stop`` is never used (it
kills every Ray process on the machine by name).  ``HOME`` points at a temporary folder, where
``ray get-auth-token --generate`` writes the cluster's token that the head, the nodes and the
driver read.  Tests skip when namespaces cannot be made (not root); under ``CI=true`` they fail
instead, so a CI that can run them does.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]
HEAD_PORT = 6380  # free: nothing else listens inside the namespace
# a private network and PID namespace; its first process dies with unshare (--kill-child),
# and the kernel then ends every process in it
UNSHARE = ["unshare", "-n", "-p", "-f", "--mount-proc", "--kill-child"]


def _ray_cli() -> str | None:
    found = Path(sys.executable).with_name("ray")
    return str(found) if found.is_file() else shutil.which("ray")


def namespace_problem() -> str | None:
    """Why a Ray cluster cannot be started here (None: it can)."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return "Ray is not installed (pip install 'lazytamp[ray]')"
    if _ray_cli() is None:
        return "the ray command is not installed"
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "unshare or ip (util-linux, iproute2) is missing"
    probe = subprocess.run(
        [*UNSHARE, "sh", "-c", "ip link set lo up"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    if probe.returncode != 0:
        return f"private network namespaces are not permitted here: {probe.stderr.strip()}"
    return None


def require_namespace() -> None:
    """Skip the test when no private Ray cluster can be made (fail under CI=true)."""
    problem = namespace_problem()
    if problem is None:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true but the Ray cluster tests cannot run: {problem}")
    pytest.skip(problem)


def cluster_script(driver: list[str], home: Path, cpus: int = 2, nodes: int = 1) -> str:
    """The shell script run in the namespace: loopback up, a token, the head (``cpus`` CPUs;
    with ``nodes`` > 1 the CPUs are one per node: a head and ``nodes - 1`` more nodes on this
    machine), then ``driver`` with ``RAY_ADDRESS`` set; its exit status is the driver's."""
    ray = shlex.quote(_ray_cli() or "ray")
    quiet = "--disable-usage-stats --include-dashboard=false"
    per_node = 1 if nodes > 1 else cpus
    lines = [
        "set -e",
        "ip link set lo up",
        f"export HOME={shlex.quote(str(home))} RAY_AUTH_MODE=token",
        f"export RAY_USAGE_STATS_ENABLED=0 RAY_ADDRESS=127.0.0.1:{HEAD_PORT}",
        f"{ray} get-auth-token --generate > /dev/null",
        f"{ray} start --head --port {HEAD_PORT} --num-cpus {per_node} {quiet}"
        f" > {shlex.quote(str(home / 'head.log'))} 2>&1",
    ]
    for k in range(1, nodes):
        log = shlex.quote(str(home / f"node{k}.log"))
        lines.append(
            f"{ray} start --address 127.0.0.1:{HEAD_PORT} --num-cpus 1"
            f" --disable-usage-stats > {log} 2>&1"
        )
    lines.append("exec " + shlex.join(driver))
    return "\n".join(lines) + "\n"


def run_in_cluster(
    driver: list[str], tmp: Path, *, cpus: int = 2, nodes: int = 1, timeout: float = 300
) -> dict[str, Any]:
    """Run ``driver`` (a command; it writes its findings as JSON to the file named by
    ``$RESULT``) in a fresh namespace with a Ray cluster; the findings."""
    home = tmp / "home"
    home.mkdir(parents=True, exist_ok=True)
    result = tmp / "result.json"
    env = {**os.environ, "RESULT": str(result), "PYTHONPATH": str(REPO)}
    env.pop("LAZYTAMP_TOKEN", None)
    proc = subprocess.run(
        [*UNSHARE, "sh", "-c", cluster_script(driver, home, cpus, nodes)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    logs = "".join(
        f"\n--- {p.name}\n{p.read_text(errors='replace')[-3000:]}"
        for p in sorted(home.glob("*.log"))
    )
    assert proc.returncode == 0, (
        f"driver exit {proc.returncode}\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}{logs}"
    )
    assert result.is_file(), f"the driver wrote no result\n{proc.stderr[-6000:]}"
    data: dict[str, Any] = json.loads(result.read_text())
    return data
