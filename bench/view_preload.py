"""Benchmark of the 3D view's time to first scene, with and without the model preload.

A tab's first scene of a rearrangement problem draws the Panda (a URDF with textured meshes).
Without preloading, the first tab waits for the URDF's parse (yourdfpy) and for the encoding of
every link's mesh as GLB, and every further tab encodes the meshes again (``ViserUrdf`` on the
bare target: the old path).  With it (``lazytamp.web.view.models``: ``preload`` of the domains'
``drawing_models`` when the view server starts, and each link's GLB encoded once), a tab only
sends the scene.  Each mode runs in a fresh Python process (the caches are per process), side
by side in one run, ``--repeat`` times alternating; the figure is ``ViewServer.show_problem``
for a client (the server side of opening a tab: it returns once every scene message is queued).

    .venv/bin/python bench/view_preload.py [--repeat 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
t_start = time.perf_counter()
from lazytamp.domains.registry import load_document
from lazytamp.domains.rearrangement.plugin import PLUGIN
from lazytamp.server.commands.view import FileSource
from lazytamp.web.view import models, scene
from lazytamp.web.view.server import ViewServer

mode = sys.argv[1]
if mode == "before":  # the old path: ViserUrdf on the bare target, nothing loaded ahead
    scene.cached_meshes = lambda target, model, root: target
doc = PLUGIN.generate("clutter", "test", 1, 0)[0].model_dump(mode="json")
checked, plugin = load_document(doc)
view = ViewServer(FileSource(doc))
out = {"mode": mode}
if mode == "after":  # what start_view does, waited for (a tab that comes after it is done)
    t = time.perf_counter()
    models.start_preload().join()
    out["preload_s"] = time.perf_counter() - t


class Tab:
    def __init__(self, i):
        self.client_id = i
        self.scene, self.gui = view.server.scene, view.server.gui


for i, key in enumerate(("first_tab_s", "second_tab_s")):
    t = time.perf_counter()
    assert view.show_problem(Tab(100 + i), checked, plugin)
    out[key] = time.perf_counter() - t
view.stop()
print("RESULT " + json.dumps(out))
"""


def run_mode(mode: str) -> dict[str, float]:
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, mode],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT "))
    return dict(json.loads(line.removeprefix("RESULT ")))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args()
    rows: dict[str, list[dict[str, float]]] = {"before": [], "after": []}
    for _ in range(args.repeat):
        for mode in rows:
            rows[mode].append(run_mode(mode))
    med = {
        mode: {k: statistics.median(r[k] for r in rs) for k in rs[0] if k != "mode"}
        for mode, rs in rows.items()
    }
    report = {
        "repeat": args.repeat,
        "median": med,
        "first_tab_speedup": med["before"]["first_tab_s"] / med["after"]["first_tab_s"],
        "second_tab_speedup": med["before"]["second_tab_s"] / med["after"]["second_tab_s"],
        "runs": rows,
    }
    for mode, m in med.items():
        print(mode, "  ".join(f"{k} {v:.2f}" for k, v in m.items()))
    print(
        f"first tab {report['first_tab_speedup']:.1f}x faster, "
        f"second tab {report['second_tab_speedup']:.1f}x faster"
    )
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
