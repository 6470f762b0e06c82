"""The 2-D pick-and-place scene (side view) and its geometry: the one home of the domain's checks.

A line of regions on the floor (intervals [lo, hi] on x), rectangular blocks standing on the
floor (centre x, width, height), and a parallel gripper whose configuration q = (x, z) is the
centre of its fingertips.  The open fingers span x in [q.x - opening/2 - finger,
q.x + opening/2 + finger] from the fingertips at height q.z upwards, so a block collides
with the gripper iff their x-intervals overlap and the block is taller than q.z.  A grasp is
the depth g of the fingertips below the held block's top, so the grasp configuration of
block b at pose x is (x, height_b - g) (the kinematics).  Transit trajectories lift to
``travel_height``, cross, and descend.

The same functions serve the samplers (streams) and the plan checker that replays a
solution's bound values (``check_plan``).
"""

from __future__ import annotations

from typing import Any, cast

from pydantic import BaseModel, ConfigDict, Field, model_validator

from lazytamp.domains.toy2d import (
    EPS,
    BlockModel,
    Conf2,
    PlanValues,
    RegionModel,
    close,
    contained,
    first_overlap,
    grasp_conf,
    in_grasp_range,
    overlaps,
    validate_model,
)


class GripperModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    x: float = 0.0
    z: float = 1.0
    opening: float = Field(default=0.25, gt=0, description="inner width between the open fingers")
    finger: float = Field(default=0.03, gt=0, description="finger thickness")
    x_min: float = -10.0
    x_max: float = 10.0


class Scene(BaseModel):
    """A 2-D pick-and-place scene; cross-field checks name the offending field."""

    model_config = ConfigDict(extra="forbid")
    regions: list[RegionModel] = Field(min_length=1)
    blocks: list[BlockModel] = Field(default_factory=list)
    gripper: GripperModel = Field(default_factory=GripperModel)
    travel_height: float = Field(1.0, gt=0)

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
        names: dict[str, str] = {}
        for i, r in enumerate(self.regions):
            if r.name in names:
                raise ValueError(f"regions.{i}.name: duplicate name {r.name!r}")
            names[r.name] = f"regions.{i}"
        for i, b in enumerate(self.blocks):
            if b.name in names:
                raise ValueError(f"blocks.{i}.name: duplicate name {b.name!r}")
            names[b.name] = f"blocks.{i}"
            if b.width > self.gripper.opening:
                raise ValueError(
                    f"blocks.{i}.width: {b.width} is wider than the gripper opening "
                    f"{self.gripper.opening}"
                )
            if region_of(self, b.name, b.x) is None:
                raise ValueError(f"blocks.{i}.x: block {b.name} at {b.x} lies in no region")
            o = first_overlap(self.blocks, i)
            if o is not None:
                raise ValueError(f"blocks.{i}.x: block {b.name} overlaps block {o.name}")
            if 2 * b.height >= self.travel_height:
                raise ValueError(
                    f"travel_height: {self.travel_height} must exceed twice block {b.name}'s "
                    f"height ({b.height})"
                )
        if not self.gripper.x_min <= self.gripper.x <= self.gripper.x_max:
            raise ValueError("gripper.x: outside [gripper.x_min, gripper.x_max]")
        return self

    def block(self, name: str) -> BlockModel:
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(name)

    def region(self, name: str) -> RegionModel:
        for r in self.regions:
            if r.name == name:
                return r
        raise KeyError(name)


def validate_scene(data: dict[str, Any]) -> Scene:
    """The scene model, or a ValueError whose message names the field (``scene.blocks.1.x: ...``)."""
    return validate_model(Scene, data)


# ---------------------------------------------------------------------------
# Geometry


def region_of(scene: Scene, block: str, x: float) -> str | None:
    b = scene.block(block)
    for r in scene.regions:
        if contained(b.width, x, r.lo, r.hi):
            return r.name
    return None


def finger_span(gripper: GripperModel, x: float) -> tuple[float, float]:
    half = gripper.opening / 2 + gripper.finger
    return x - half, x + half


def conf_free(gripper: GripperModel, q: Conf2, wo: float, ho: float, xo: float) -> bool:
    """The gripper at q (fingertips at height q[1]) misses a block of width wo, height ho at xo."""
    lo, hi = finger_span(gripper, q[0])
    overlap = lo < xo + wo / 2 - EPS and xo - wo / 2 < hi - EPS
    return not overlap or ho <= q[1] + EPS


def reachable(gripper: GripperModel, q: Conf2) -> bool:
    return gripper.x_min - EPS <= q[0] <= gripper.x_max + EPS and q[1] > 0


def transit(q1: Conf2, q2: Conf2, height: float) -> tuple[tuple[float, ...], ...]:
    """Lift to the travel height, cross, descend: four waypoints."""
    return (tuple(q1), (q1[0], height), (q2[0], height), tuple(q2))


# ---------------------------------------------------------------------------
# Replaying a plan


def check_plan(scene: Scene, goal: list[list[str]], plan: PlanValues) -> list[str]:
    """Replay a plan (per action its name and parameter values) through the geometry.

    Returns the violations found (empty: the plan is valid and reaches the goal)."""
    g = scene.gripper
    poses = {b.name: b.x for b in scene.blocks}
    dims = {b.name: (b.width, b.height) for b in scene.blocks}
    widths = {name: wh[0] for name, wh in dims.items()}
    conf: Conf2 = (g.x, g.z)
    holding: tuple[str, float] | None = None
    errors: list[str] = []

    def clear(q: Conf2, skip: str, step: int, what: str) -> None:
        for o, xo in poses.items():
            if o != skip and not conf_free(g, q, dims[o][0], dims[o][1], xo):
                errors.append(f"step {step}: gripper at {what} {q} collides with {o}")

    def check_motion(v: dict[str, Any], b: str, step: int) -> Conf2:
        q1, t, q2 = cast(Conf2, tuple(v["?q1"])), v["?t"], cast(Conf2, tuple(v["?q2"]))
        if not close(q1, conf):
            errors.append(f"step {step}: starts from {q1}, gripper is at {conf}")
        if not (close(t[0], q1) and close(t[-1], q2)):
            errors.append(f"step {step}: trajectory does not join {q1} to {q2}")
        if not reachable(g, q2):
            errors.append(f"step {step}: configuration {q2} is out of reach")
        # the vertical segments end at q1 (checked by the previous step) and q2 (below)
        for a, c in zip(t, t[1:], strict=False):
            if abs(a[1] - c[1]) < EPS and a[1] < scene.travel_height - EPS:
                errors.append(f"step {step}: horizontal segment below the travel height")
        return q2

    for step, (name, v) in enumerate(plan):
        b = v["?b"]
        if b not in dims:
            errors.append(f"step {step}: unknown block {b}")
            continue
        w, h = dims[b]
        gdepth = float(v["?g"])
        if not in_grasp_range(h, gdepth):
            errors.append(f"step {step}: grasp depth {gdepth} outside the grasp range of {b}")
        if name == "pick":
            if holding is not None:
                errors.append(f"step {step}: pick while holding {holding[0]}")
            if b not in poses or not close(poses[b], v["?p"]):
                errors.append(f"step {step}: {b} is not at {v['?p']}")
            q2 = check_motion(v, b, step)
            if not close(q2, grasp_conf(h, float(v["?p"]), gdepth)):
                errors.append(f"step {step}: {q2} is not the grasp configuration")
            clear(q2, b, step, "grasp")
            poses.pop(b, None)
            holding = (b, gdepth)
            conf = q2
        elif name == "place":
            if holding is None or holding[0] != b or not close(holding[1], gdepth):
                errors.append(f"step {step}: place of {b} with grasp {gdepth} not held")
            x = float(v["?p"])
            r = scene.region(v["?r"])
            if not contained(w, x, r.lo, r.hi):
                errors.append(f"step {step}: pose {x} of {b} is not inside region {r.name}")
            for o in overlaps(w, x, poses, widths):
                errors.append(f"step {step}: {b} at {x} overlaps {o}")
            q2 = check_motion(v, b, step)
            if not close(q2, grasp_conf(h, x, gdepth)):
                errors.append(f"step {step}: {q2} is not the grasp configuration")
            clear(q2, b, step, "release")
            poses[b] = x
            holding = None
            conf = q2
        else:
            errors.append(f"step {step}: unknown action {name}")
    for fact in goal:
        if fact[0] == "on":
            b, target = fact[1], fact[2]
            if b not in poses or region_of(scene, b, poses[b]) != target:
                errors.append(f"goal {fact}: {b} does not end in region {target}")
    return errors
