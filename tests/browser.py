"""Headless Chromium for the tests that look at a page as a person would.

The browser is Debian's ``chromium`` (``/usr/bin/chromium``), driven by the ``playwright``
package with ``executable_path``; playwright's own browser downloads are never used.  When
chromium is missing, it is installed with apt if this process is root; otherwise the browser
tests skip with the reason, except under ``CI=true``, where they must run and fail instead.

Launch flags: WebGL works headless only through ANGLE on SwiftShader
(``--use-gl=angle --use-angle=swiftshader --enable-unsafe-swiftshader``; ``--use-gl=swiftshader``
breaks it); the rest keeps Chromium from reaching the network on its own (component updates,
sync, background networking) and from using /dev/shm, which is small in containers.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


def _install_chromium() -> str | None:
    """Install Debian's chromium with apt; None when it is there, else why it is not."""
    if CHROMIUM.exists():
        return None
    if os.geteuid() != 0:
        return f"{CHROMIUM} is missing and installing it needs root (apt-get install chromium)"
    if shutil.which("apt-get") is None:
        return f"{CHROMIUM} is missing and this system has no apt-get to install it"
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-q"], ["apt-get", "install", "-y", "-q", "chromium"]):
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1200)
        if proc.returncode != 0:
            return f"{' '.join(cmd)} failed: {(proc.stderr or proc.stdout)[-500:]}"
    return None if CHROMIUM.exists() else f"apt installed chromium but {CHROMIUM} is absent"


def unavailable(reason: str) -> None:
    """Skip with ``reason``, or fail under CI=true, where browser tests must run."""
    if os.environ.get("CI") == "true":
        pytest.fail(f"browser tests must run under CI=true: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def browser():
    """A headless Debian Chromium (playwright ``Browser``), shared by the session's tests."""
    reason = _install_chromium()
    if reason is not None:
        unavailable(reason)
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:  # the test extras install it
        unavailable(f"the playwright package is not installed: {exc}")
    with sync_playwright() as pw:
        chromium = pw.chromium.launch(
            executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS
        )
        try:
            yield chromium
        finally:
            chromium.close()
