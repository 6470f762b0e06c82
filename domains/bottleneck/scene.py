"""The bottleneck scene: blocks on a start shelf, bins (intervals on a line) with fixed clutter.

Shares the line geometry of the 2-D pick-and-place domain (``domains/toy2d.py``): a pose is the
x of a block's centre, a grasp the depth of the fingertips below its top, the kinematics
q = (x, height - g), reachable within [x_min, x_max].
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from lazytamp.domains import toy2d as line
from lazytamp.domains.toy2d import EPS, BlockModel, PlanValues

__all__ = ["BinModel", "Scene", "check_plan", "clear_of_clutter", "validate_scene"]


class BinModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    lo: float
    hi: float
    lid: bool = Field(False, description="closed by a lid that must be opened first")
    clutter: list[tuple[float, float]] = Field(
        default_factory=list, description="fixed obstacles inside the bin: [lo, hi] intervals"
    )

    _check_name = field_validator("name")(line.pddl_name)

    @model_validator(mode="after")
    def _intervals(self) -> BinModel:
        if not self.lo < self.hi:
            raise ValueError(f"bin {self.name}: lo ({self.lo}) must be below hi ({self.hi})")
        for i, (a, b) in enumerate(self.clutter):
            if not a < b:
                raise ValueError(f"bin {self.name}: clutter {i} must have lo < hi")
        return self


class Scene(BaseModel):
    model_config = ConfigDict(extra="forbid")
    shelf: tuple[float, float] = Field(description="[lo, hi] of the start shelf")
    bins: list[BinModel] = Field(min_length=1)
    blocks: list[BlockModel] = Field(min_length=1)
    x_min: float = -10.0
    x_max: float = 10.0

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
        names: set[str] = set()
        for i, r in enumerate(self.bins):
            if r.name in names:
                raise ValueError(f"bins.{i}.name: duplicate name {r.name!r}")
            names.add(r.name)
        for i, b in enumerate(self.blocks):
            if b.name in names:
                raise ValueError(f"blocks.{i}.name: duplicate name {b.name!r}")
            names.add(b.name)
            if not line.contained(b.width, b.x, *self.shelf):
                raise ValueError(f"blocks.{i}.x: block {b.name} at {b.x} is not on the shelf")
            o = line.first_overlap(self.blocks, i)
            if o is not None:
                raise ValueError(f"blocks.{i}.x: block {b.name} overlaps block {o.name}")
        return self

    def block(self, name: str) -> BlockModel:
        return next(b for b in self.blocks if b.name == name)

    def bin(self, name: str) -> BinModel:
        return next(r for r in self.bins if r.name == name)


def validate_scene(data: dict[str, Any]) -> Scene:
    """The scene model, or a ValueError whose message names the field (``scene.bins.0.lo: ...``)."""
    return line.validate_model(Scene, data)


def clear_of_clutter(width: float, x: float, clutter: list[tuple[float, float]]) -> bool:
    lo, hi = x - width / 2, x + width / 2
    return all(hi <= a + EPS or lo >= b - EPS for a, b in clutter)


def check_plan(scene: Scene, goal: list[list[str]], plan: PlanValues) -> list[str]:
    """Replay the plan's bound values; the violations found (empty: valid and goal reached)."""
    poses = {b.name: b.x for b in scene.blocks}
    dims = {b.name: (b.width, b.height) for b in scene.blocks}
    widths = {name: wh[0] for name, wh in dims.items()}
    opened = {r.name for r in scene.bins if not r.lid}
    stored: set[str] = set()
    holding: tuple[str, float] | None = None
    errors: list[str] = []
    for step, (name, v) in enumerate(plan):
        if name == "open-lid":
            if holding is not None:
                errors.append(f"step {step}: opening a lid while holding {holding[0]}")
            opened.add(v["?r"])
            continue
        b = v["?b"]
        w, h = dims[b]
        g = float(v["?g"])
        if not line.in_grasp_range(h, g):
            errors.append(f"step {step}: grasp depth {g} outside the grasp range of {b}")
        x = float(v["?p"])
        q = line.grasp_conf(h, x, g)
        if not line.close(v["?q"], q) or not scene.x_min <= q[0] <= scene.x_max:
            errors.append(f"step {step}: {v['?q']} is not a reachable grasp configuration")
        if name == "pick":
            if holding is not None or b not in poses or not line.close(poses[b], x):
                errors.append(f"step {step}: cannot pick {b} at {x}")
            poses.pop(b, None)
            holding = (b, g)
        elif name == "place":
            r = scene.bin(v["?r"])
            if holding is None or holding[0] != b or not line.close(holding[1], g):
                errors.append(f"step {step}: {b} is not held with grasp {g}")
            if r.name not in opened:
                errors.append(f"step {step}: bin {r.name} is closed")
            if not line.contained(w, x, r.lo, r.hi) or not clear_of_clutter(w, x, r.clutter):
                errors.append(f"step {step}: pose {x} is not free inside bin {r.name}")
            for o in line.overlaps(w, x, poses, widths):
                errors.append(f"step {step}: {b} at {x} overlaps {o}")
            poses[b] = x
            stored.add(b)
            holding = None
        else:
            errors.append(f"step {step}: unknown action {name}")
    for fact in goal:
        if fact[0] == "stored" and fact[1] not in stored:
            errors.append(f"goal {fact}: {fact[1]} is not stored in a bin")
    return errors
