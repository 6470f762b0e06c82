"""File permissions in tests that may run as root (which ignores them): the block runs with
the effective ids of 'nobody', in a folder 'nobody' can enter (pytest's own tmp tree is
private to its user)."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

NOBODY = 65534


@contextlib.contextmanager
def unprivileged() -> Iterator[None]:
    """File permissions apply inside: as 'nobody' when this process is root."""
    if os.geteuid() != 0:
        yield
        return
    os.setegid(NOBODY)
    os.seteuid(NOBODY)
    try:
        yield
    finally:
        os.seteuid(0)
        os.setegid(0)


@contextlib.contextmanager
def shared_folder() -> Iterator[Path]:
    """A new folder under the system's temp folder (mode 755), removed afterwards."""
    folder = Path(tempfile.mkdtemp(prefix="lazytamp-perm-"))
    folder.chmod(0o755)
    try:
        yield folder
    finally:
        folder.chmod(0o755)
        shutil.rmtree(folder, ignore_errors=True)
