"""Helpers for benches that compare this checkout's code with another revision's.

``baseline_tree`` checks a git revision out once as a detached worktree under the system temp
folder (or takes the path of a checkout as it is); ``use_packages_of`` makes ``lazytamp.<folder>``
import from a given checkout, whichever tree is installed.  Neither has side effects at import.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def use_packages_of(checkout: Path, folders: Sequence[str] = ("planner",)) -> None:
    """Import ``lazytamp.<folder>`` for each of ``folders`` from ``checkout``: links
    ``<tmp>/lazytamp/<folder> -> <checkout>/<folder>`` first on ``sys.path`` take precedence over
    the editable install's finder.  Call it before anything imports those packages."""
    links = Path(tempfile.mkdtemp(prefix="lazytamp-bench-")) / "lazytamp"
    links.mkdir()
    for folder in folders:
        (links / folder).symlink_to(Path(checkout) / folder, target_is_directory=True)
    sys.path.insert(0, str(links.parent))


def script_command(
    tree: Path, script: str, argv: Sequence[str], folders: Sequence[str]
) -> list[str]:
    """The command that runs ``tree``'s own copy of ``script`` (a path relative to a checkout's
    root) with ``argv``, in a fresh interpreter that imports ``lazytamp.<folder>`` for each of
    ``folders`` from ``tree`` (``use_packages_of``) and ``tree``'s ``bench`` first on its path."""
    path = str(Path(tree) / script)
    code = "\n".join(
        [
            "import runpy, sys",
            "from pathlib import Path",
            f"sys.path.insert(0, {str(ROOT / 'bench')!r})",
            "from checkouts import use_packages_of",
            f"use_packages_of(Path({str(tree)!r}), {tuple(folders)!r})",
            "sys.path.remove(" + repr(str(ROOT / "bench")) + ")",
            f"sys.path.insert(0, {str(Path(path).parent)!r})",
            f"sys.argv = [{path!r}, *{list(argv)!r}]",
            f"runpy.run_path({path!r}, run_name='__main__')",
        ]
    )
    return [sys.executable, "-c", code]


def baseline_tree(ref: str, marker: str) -> Path:
    """The checkout ``ref`` names: a path holding ``marker`` (a file relative to a checkout's
    root) as it is, else a git revision checked out as a detached worktree (once) under the
    system temp folder."""
    path = Path(ref)
    if (path / marker).is_file():
        return path
    sha = subprocess.run(
        ["git", "rev-parse", "--verify", f"{ref}^{{commit}}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    if sha.returncode != 0:
        raise SystemExit(f"--baseline: {ref!r} is neither a checkout nor a git revision")
    tree = Path(tempfile.gettempdir()) / f"lazytamp-bench-{sha.stdout.strip()[:12]}"
    if not (tree / marker).is_file():
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(tree), sha.stdout.strip()],
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
    return tree
