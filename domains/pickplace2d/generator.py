"""Seeded generator of 2-D pick-and-place problems of growing size (family "growing").

Problem i of ``count`` has 1 + i * max_blocks // count blocks (1 .. max_blocks), standing in a
"start" region; the goals put 1 .. 3 of them into the regions "red" and "blue".  In about half
of the problems with two or more blocks one goal block is obstructed: another, taller block
stands next to it, closer than a finger's thickness, so no grasp of the goal block is collision-free until the obstructing
block has been moved away (the skeleton must pick and place it first).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lazytamp.domains.pickplace2d.scene import Scene
from lazytamp.domains.registry import ProblemDocument
from lazytamp.domains.toy2d import check_split, pose_free, problem_rng

FAMILIES = ("growing",)
START = (0.0, 2.4)
TARGETS = {"red": (3.0, 4.0), "blue": (4.5, 5.5)}
GRIPPER = {"x": 2.7, "z": 1.0, "opening": 0.25, "finger": 0.03, "x_min": -0.5, "x_max": 6.0}


def layout(
    n: int,
) -> tuple[tuple[float, float], dict[str, tuple[float, float]], dict[str, float]]:
    """Start region, target regions and gripper for n blocks (the start widens beyond 4 blocks)."""
    shift = max(0.0, 0.6 * n - START[1])
    targets = {k: (lo + shift, hi + shift) for k, (lo, hi) in TARGETS.items()}
    gripper = dict(GRIPPER, x=GRIPPER["x"] + shift, x_max=GRIPPER["x_max"] + shift)
    return (START[0], START[1] + shift), targets, gripper


def _scene_blocks(
    rng: np.random.Generator, n: int, obstruct: bool, start: tuple[float, float]
) -> list[dict[str, Any]]:
    blocks: list[dict[str, Any]] = []
    obstruct = obstruct and n >= 2  # the obstructing block is one of the n blocks
    for i in range(n - 1 if obstruct else n):
        w = float(rng.uniform(0.1, 0.2))
        h = float(rng.uniform(0.1, 0.3))
        for _ in range(1000):
            x = float(rng.uniform(start[0] + w / 2, start[1] - w / 2))
            if all(pose_free(w, x, b["width"], b["x"]) and abs(x - b["x"]) > 0.35 for b in blocks):
                break
        else:
            raise RuntimeError("could not place the blocks")  # pragma: no cover - START is wide
        blocks.append(
            {"name": f"b{i + 1}", "x": round(x, 4), "width": round(w, 4), "height": round(h, 4)}
        )
    if obstruct:
        target = blocks[0]
        # a taller block next to the goal block, closer than a finger (0.03): no grasp of the
        # goal block clears it, while about 29% of its own grasps clear the goal block
        w = 0.12
        x = target["x"] + target["width"] / 2 + 0.01 + w / 2
        if x + w / 2 > start[1]:
            x = target["x"] - target["width"] / 2 - 0.01 - w / 2
        blocks.append(
            {
                "name": f"b{n}",
                "x": round(x, 4),
                "width": w,
                "height": round(1.6 * target["height"], 4),
            }
        )
    return blocks


def generate(
    family: str, split: str, count: int, seed: int, max_blocks: int = 4
) -> list[ProblemDocument]:
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r} for pickplace2d; known: {', '.join(FAMILIES)}")
    checked_split = check_split(split)
    if count < 1:
        raise ValueError(f"count must be at least 1, got {count}")
    docs = []
    for i in range(count):
        rng = problem_rng(seed, i, split)
        n = 1 + i * max_blocks // count
        start, targets, gripper = layout(n)
        for _ in range(100):
            obstruct = bool(rng.random() < 0.5)
            blocks = _scene_blocks(rng, n, obstruct, start)
            scene = {
                "regions": [{"name": "start", "lo": start[0], "hi": start[1]}]
                + [{"name": k, "lo": lo, "hi": hi} for k, (lo, hi) in targets.items()],
                "blocks": blocks,
                "gripper": gripper,
                "travel_height": 1.0,
            }
            try:
                Scene.model_validate(scene)
                break
            except ValueError:  # the obstructing block left the start region: draw again
                continue
        k = int(rng.integers(1, min(n, 3) + 1))
        goal_blocks = (
            [0] + [int(j) for j in rng.choice(np.arange(1, n), size=k - 1, replace=False)]
            if n > 1
            else [0]
        )
        goal = [["on", blocks[j]["name"], str(rng.choice(list(TARGETS)))] for j in goal_blocks]
        docs.append(
            ProblemDocument(
                domain="pickplace2d",
                name=f"pickplace2d-{family}-{split}-{seed}-{i}",
                family=family,
                split=checked_split,
                seed=seed,
                scene=scene,
                goal=goal,
            )
        )
    return docs
