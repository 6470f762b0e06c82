"""Checks of the command line's file and number arguments shared by the commands, made before a
command spends any time: each returns why the argument cannot be used (a message naming it), or
None when it can."""

from __future__ import annotations

import math
import os
from pathlib import Path


def time_limit_problem(seconds: float | None) -> str | None:
    """``--time-limit`` must be a positive finite number of seconds (``nan`` and ``inf`` are
    not; leave the flag out where a command allows no limit)."""
    if seconds is None or (math.isfinite(seconds) and seconds > 0):
        return None
    return f"--time-limit must be a positive finite number of seconds, got {seconds}"


def input_problem(path: str | Path) -> str | None:
    """A missing path and a directory are named as such; anything else that exists (a regular
    file, a pipe, ``/dev/null``) is left to be read, and the reader names what is wrong in it."""
    p = Path(path)
    if not p.exists():
        return f"no such file: {path}"
    if p.is_dir():
        return f"{path}: is a directory, not a file"
    return None


def output_problem(path: str | Path, flag: str = "--json") -> str | None:
    """Whether ``flag``'s output file can be written at ``path``: its directory exists and is
    writable, and the path is not a directory nor a read-only file."""
    p = Path(path)
    parent = p.parent
    if p.is_dir():
        return f"cannot write {flag} {path}: is a directory"
    if not parent.is_dir():
        return f"cannot write {flag} {path}: no such directory {parent}"
    if p.exists():
        if not os.access(p, os.W_OK):
            return f"cannot write {flag} {path}: permission denied"
    elif not os.access(parent, os.W_OK | os.X_OK):
        return f"cannot write {flag} {path}: directory {parent} is not writable"
    return None
