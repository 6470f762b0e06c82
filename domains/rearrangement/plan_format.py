"""The plan document of the rearrangement domain.

Produced by ``plugin.solution_to_json`` from a LAZY solution (Algorithm 1's output: a skeleton
with every stream bound) and read by the replay validator.  Per action: its name and object
arguments, the block's world pose where it is picked or placed, the grasp (the block's pose in
the ``panda_grasptarget`` frame), the joint trajectory as segments of 7-value waypoints in
radians with the gripper state, and the planner's bound parameters.

Pick = transit (empty hand, previous conf -> pre-grasp) + approach (-> grasp conf) + retreat
(holding, -> pre-grasp).  Place / stack = transfer (holding) + approach (holding) + retreat (empty,
gripper open).  Consecutive segments join exactly (last waypoint = next first).
Poses are ``[x, y, z, qx, qy, qz, qw]`` (pybullet's quaternion order).
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from lazytamp.domains.registry import PlanError

Pose7 = tuple[float, ...]  # [x, y, z, qx, qy, qz, qw]
Conf = tuple[float, ...]  # 7 joint values in radians

ACTION_NAMES = ("pick", "place", "stack", "unstack")


class Segment(BaseModel):
    model_config = ConfigDict(extra="forbid")

    kind: Literal["transit", "approach", "retreat", "transfer"]
    holding: str | None = None
    gripper: Literal["open", "closed"] = "open"
    path: list[Conf] = Field(min_length=1, description="joint waypoints in radians, in order")

    @field_validator("path")
    @classmethod
    def _finite(cls, v: list[Conf]) -> list[Conf]:
        for i, q in enumerate(v):
            if len(q) != 7:
                raise ValueError(f"waypoint {i} has {len(q)} values; a Panda conf has 7 joints")
            if not all(math.isfinite(x) for x in q):
                raise ValueError(f"waypoint {i} has a non-finite value: {list(q)}")
        return v


class PlanAction(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: Literal["pick", "place", "stack", "unstack"]
    args: tuple[str, str] = Field(description="[block, support]: a table name or the lower block")
    pose: Pose7 = Field(description="the block's world pose where it is picked / placed")
    grasp: Pose7 = Field(description="the block's pose in the grasp-target frame")
    segments: list[Segment] = Field(min_length=1)
    bindings: dict[str, Any] = Field(default_factory=dict)

    @field_validator("pose", "grasp")
    @classmethod
    def _unit_quaternion(cls, v: Pose7) -> Pose7:
        if len(v) != 7:
            raise ValueError(f"expected [x, y, z, qx, qy, qz, qw] (7 numbers), got {len(v)}")
        if not all(math.isfinite(x) for x in v):
            raise ValueError(f"non-finite value in {list(v)}")
        n = math.sqrt(sum(x * x for x in v[3:]))
        if abs(n - 1.0) > 1e-3:
            raise ValueError(f"quaternion {list(v[3:])} is not of unit length (norm {n:.4f})")
        return v

    def label(self) -> str:
        return f"{self.name} {' '.join(self.args)}"


class PlanDocument(BaseModel):
    model_config = ConfigDict(extra="forbid")

    domain: Literal["rearrangement"] = "rearrangement"
    problem: str = "problem"
    actions: list[PlanAction] = Field(default_factory=list)
    stats: dict[str, Any] = Field(default_factory=dict)


class PlanFormatError(PlanError):
    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}" if field else message)
        self.field = field
        self.message = message


def load_plan(data: Any) -> PlanDocument:
    """Validate a plan JSON object; ``PlanFormatError`` names the first bad field."""
    try:
        return PlanDocument.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        path = ""
        for part in first["loc"]:
            path += f"[{part}]" if isinstance(part, int) else (f".{part}" if path else str(part))
        raise PlanFormatError(path, first["msg"].removeprefix("Value error, ")) from None
