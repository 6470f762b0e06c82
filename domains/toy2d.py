"""What the two toy 2-D domains (pickplace2d, bottleneck) share: the line geometry, the scene
pieces and checks, the samplers, and the plugin hooks built on them.

Both domains live on a line seen from the side.  A block is a rectangle standing on the floor
(centre x, width, height); a region (or bin) an interval [lo, hi] of the line.  A pose is the x
of a block's centre, a grasp the depth g of the fingertips below the block's top, so the
kinematics give the configuration q = (x, height - g) that holds a block at pose x; two blocks
collide iff their intervals overlap.  The same functions serve the samplers (the streams), the
document checks and the replay of a plan's bound values.  The ports of PDDLStream's examples
(continuous_tamp, discrete_tamp: ``lazytamp.domains.pddlstream_port``) build on the scene
pieces (a region, names, seeded splits) and the plugin hooks too.

The hooks both implement alike (``Toy2DPlugin``): the solution JSON (per action its name,
arguments and bound values, plus the violations the replay finds) and the plan validator over
that JSON; and the pieces of their scene drawings (the line's x and height as the drawing's x
and z, each body a thin box).
"""

from __future__ import annotations

import re
from abc import abstractmethod
from collections.abc import Callable, Iterator, Mapping
from functools import cache
from pathlib import Path
from typing import Any, Literal, TypeVar, cast

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from lazytamp.domains.hooks import RGB, Body, GoalMarker
from lazytamp.domains.registry import CheckedDocument, DomainPlugin, PlanError, Verdict
from lazytamp.planner.events import to_jsonable
from lazytamp.planner.pddl import load_domain, load_streams
from lazytamp.planner.pddl.model import Domain, StreamFile
from lazytamp.planner.structs import LazyResult

NAME = re.compile(r"^[a-z][a-z0-9_-]*$")
EPS = 1e-9
GRASP_RANGE = (0.2, 0.8)  # grasp depth as a fraction of the block height
Conf2 = tuple[float, float]  # (x, z) of the fingertips' centre
PlanValues = list[tuple[str, dict[str, Any]]]  # per action: its name and parameter values
M = TypeVar("M", bound=BaseModel)
S = TypeVar("S", bound=BaseModel)


def pddl_name(v: str) -> str:
    """A field validator: ``v`` must be a PDDL name."""
    if not NAME.match(v):
        raise ValueError(f"{v!r} is not a PDDL name (lower-case letter, then [a-z0-9_-])")
    return v


class BlockModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    x: float = Field(description="centre of the block on the line")
    width: float = Field(gt=0)
    height: float = Field(gt=0)

    _check_name = field_validator("name")(pddl_name)


class RegionModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    lo: float
    hi: float

    _check_name = field_validator("name")(pddl_name)

    @model_validator(mode="after")
    def _interval(self) -> RegionModel:
        if not self.lo < self.hi:
            raise ValueError(f"region {self.name}: lo ({self.lo}) must be below hi ({self.hi})")
        return self


def validate_model(model: type[M], data: dict[str, Any]) -> M:
    """``model`` of ``data``, or a ValueError whose message names the field
    (``scene.blocks.1.x: ...``)."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if ":" in msg.split(" ")[0]:  # a cross-field message already naming its field
            raise ValueError(f"scene.{msg}") from None
        raise ValueError(f"scene.{loc}: {msg}" if loc else f"scene: {msg}") from None


# ---------------------------------------------------------------------------
# Geometry


def contained(width: float, x: float, lo: float, hi: float) -> bool:
    return lo - EPS <= x - width / 2 and x + width / 2 <= hi + EPS


def pose_free(wb: float, xb: float, wo: float, xo: float) -> bool:
    """Block of width wb at xb and block of width wo at xo do not overlap."""
    return abs(xb - xo) >= (wb + wo) / 2 - EPS


def grasp_conf(height: float, x: float, g: float) -> Conf2:
    """Kinematics: the configuration holding a block of this height at pose x with grasp depth g."""
    return (float(x), float(height - g))


def in_grasp_range(height: float, g: float) -> bool:
    return GRASP_RANGE[0] * height - EPS <= g <= GRASP_RANGE[1] * height + EPS


def close(a: Any, b: Any, tol: float = 1e-6) -> bool:
    """Two values (numbers, or nested sequences of numbers) equal within ``tol``."""
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(close(x, y, tol) for x, y in zip(a, b, strict=True))
    try:
        return abs(float(a) - float(b)) <= tol
    except (TypeError, ValueError):
        return bool(a == b)


def overlaps(
    width: float, x: float, poses: Mapping[str, float], widths: Mapping[str, float]
) -> list[str]:
    """The blocks at ``poses`` that a block of ``width`` at ``x`` overlaps."""
    return [o for o, xo in poses.items() if not pose_free(width, x, widths[o], xo)]


def first_overlap(blocks: list[BlockModel], i: int) -> BlockModel | None:
    """The first of ``blocks[:i]`` that block ``i`` overlaps."""
    b = blocks[i]
    return next((o for o in blocks[:i] if not pose_free(b.width, b.x, o.width, o.x)), None)


# ---------------------------------------------------------------------------
# Samplers (one numpy Generator drives every sampler of a problem: a seed fixes every sample)


def grasp_sampler(
    blocks: Mapping[str, BlockModel], rng: np.random.Generator
) -> Callable[[str], Iterator[tuple[float]]]:
    """sample-grasp(b) -> g: a depth uniform in the grasp range of b's height."""

    def sample_grasp(b: str) -> Iterator[tuple[float]]:
        h = blocks[b].height
        lo, hi = GRASP_RANGE[0] * h, GRASP_RANGE[1] * h
        while True:
            yield (float(rng.uniform(lo, hi)),)

    return sample_grasp


def place_sampler(
    blocks: Mapping[str, BlockModel],
    intervals: Mapping[str, tuple[float, float]],
    rng: np.random.Generator,
    free: Callable[[float, float, str], bool] | None = None,
) -> Callable[[str, str], Iterator[tuple[float] | None]]:
    """sample-place(b, r) -> p: a centre uniform over the poses that keep b inside interval r;
    a sample that ``free(width, x, r)`` rejects is a failed attempt."""

    def sample_place(b: str, r: str) -> Iterator[tuple[float] | None]:
        w = blocks[b].width
        lo, hi = intervals[r][0] + w / 2, intervals[r][1] - w / 2
        if lo > hi:
            return  # the block does not fit: exhausted
        while True:
            x = float(rng.uniform(lo, hi))
            yield (x,) if free is None or free(w, x, r) else None

    return sample_place


def pose_test(blocks: Mapping[str, BlockModel]) -> Callable[[str, float, str, float], bool]:
    """test-cfree-pose(b, p, o, p2): b at p and o at p2 do not overlap."""

    def test_cfree_pose(b: str, p: float, o: str, p2: float) -> bool:
        return pose_free(blocks[b].width, p, blocks[o].width, p2)

    return test_cfree_pose


def check_split(split: str) -> Literal["train", "test"]:
    if split in ("train", "test"):
        return cast(Literal["train", "test"], split)
    raise ValueError(f"split must be 'train' or 'test', got {split!r}")


def problem_rng(seed: int, index: int, split: str) -> np.random.Generator:
    """The generator of problem ``index`` of a (seed, split) batch."""
    return np.random.default_rng([seed, index, 0 if split == "train" else 1])


@cache
def load_pddl(folder: Path) -> tuple[Domain, StreamFile]:
    """The parsed domain.pddl and stream.pddl of a domain's folder (parsed once per process)."""
    domain = load_domain(folder / "domain.pddl")
    return domain, load_streams(folder / "stream.pddl", domain)


def pose_name(block: str) -> str:
    """The object naming a block's initial pose."""
    return f"p-{block}"


# ---------------------------------------------------------------------------
# Drawing: the line's x is the drawing's x, heights are z; bodies are thin boxes at y = 0

DEPTH = 0.1  # extent of a drawn body along y
COLOURS: dict[str, RGB] = {
    "red": (0.85, 0.2, 0.2),
    "blue": (0.2, 0.35, 0.85),
    "green": (0.2, 0.7, 0.3),
    "purple": (0.55, 0.3, 0.7),
}
BLOCK_COLOUR: RGB = (0.9, 0.6, 0.2)
FLOOR_THICKNESS = 0.02


def draw_interval(name: str, lo: float, hi: float, kind: str) -> Body:
    """A region / bin: a flat box on the floor, coloured after its name when that is a colour."""
    return Body(
        name=name,
        shape="box",
        position=((lo + hi) / 2, 0.0, -FLOOR_THICKNESS / 2),
        size=(hi - lo, DEPTH, FLOOR_THICKNESS),
        color=COLOURS.get(name, (0.7, 0.7, 0.7)),
        label=name,
        kind=kind,
    )


def draw_box(
    name: str, x: float, bottom: float, width: float, height: float, color: RGB, kind: str
) -> Body:
    """An upright box of the line: centre ``x``, from ``bottom`` up by ``height``."""
    return Body(
        name=name,
        shape="box",
        position=(x, 0.0, bottom + height / 2),
        size=(width, DEPTH, height),
        color=color,
        label=name,
        kind=kind,
    )


def draw_block(b: BlockModel) -> Body:
    return draw_box(b.name, b.x, 0.0, b.width, b.height, BLOCK_COLOUR, "block")


def goal_marker(fact: list[str], target: str, lo: float, hi: float) -> GoalMarker:
    return GoalMarker(
        body=fact[1],
        target=target,
        position=((lo + hi) / 2, 0.0, 0.0),
        label=" ".join(fact),
        color=COLOURS.get(target, (1.0, 0.85, 0.0)),
    )


# ---------------------------------------------------------------------------
# The shared plugin hooks


class ToyPlan(BaseModel):
    """The solution JSON of a toy 2-D domain, as the plan validator reads it."""

    model_config = ConfigDict(extra="allow")

    class Action(BaseModel):
        model_config = ConfigDict(extra="forbid")
        action: str
        args: list[str] = Field(default_factory=list)
        values: dict[str, Any]

    plan: list[Action]


def step_of(violation: str) -> int | None:
    """The action index of a replay message ``step N: ...`` (None: a goal violation)."""
    head = violation.split(":", 1)[0].split()
    return int(head[1]) if len(head) == 2 and head[0] == "step" and head[1].isdigit() else None


class Toy2DPlugin(DomainPlugin[S]):
    """The hooks both toy domains implement the same way over their own ``check_plan``."""

    folder: Path

    @abstractmethod
    def check_plan(self, checked: CheckedDocument[S], plan: PlanValues) -> list[str]:
        """Replay a plan's bound values through the geometry; the violations found."""

    def pddl(self) -> tuple[Domain, StreamFile]:
        return load_pddl(self.folder)

    def violations(self, checked: CheckedDocument[S], result: LazyResult) -> list[str]:
        """The violations the replay finds in ``result``'s plan (empty: valid, goal reached)."""
        return self.check_plan(checked, [(a.name, a.values) for a in result.plan or []])

    def solution_to_json(self, checked: CheckedDocument[S], result: LazyResult) -> dict[str, Any]:
        plan = [
            {"action": a.name, "args": list(a.args), "values": to_jsonable(a.values)}
            for a in result.plan or []
        ]
        out: dict[str, Any] = {"domain": self.name, "problem": checked.name, "plan": plan}
        if result.plan is not None:
            out["violations"] = self.violations(checked, result)
        return out

    def validate(self, checked: CheckedDocument[S], plan: Any) -> Verdict:
        try:
            actions = ToyPlan.model_validate(plan).plan
        except ValidationError as exc:
            err = exc.errors()[0]
            loc = ".".join(str(p) for p in err["loc"])
            raise PlanError(f"{loc}: {err['msg']}" if loc else err["msg"]) from None
        values = [(a.action, a.values) for a in actions]
        try:
            errors = self.check_plan(checked, values)
        except KeyError as exc:
            raise PlanError(f"plan: an action lacks the value of {exc.args[0]}") from None
        except (TypeError, ValueError) as exc:
            raise PlanError(f"plan: {exc}") from None
        if errors:
            return Verdict(False, errors[0], step_of(errors[0]), 0, len(actions))
        return Verdict(True, None, None, 0, len(actions))
