"""Problem documents of the rearrangement domain (paper, Section "Experimental Results").

A rearrangement problem is a ``lazytamp.domains.registry.ProblemDocument`` whose ``scene`` is a
``RearrangementScene``: the four tables, the blocks and blockers with their start poses
(x, y, z of the centre and yaw), and the arm's start configuration.  The initial "on" relations
are not stored: they follow from the geometry (``supports``).  Goals are ``["on", block, support]``
facts where the support is a table or a block.

``check_problem(doc)`` validates the scene (field types, then geometry: every block rests on a
table top or on another block, no two objects interpenetrate, the arm's conf is inside the joint
limits) and the goal; errors are ``DocumentError`` with a message that names the field, e.g.
``scene.blocks[2].pose: a block must rest on a table or a block (bottom at z=0.500)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from lazytamp.domains.rearrangement.constants import (
    BLOCK_SIZE,
    BLOCKER_SIZE,
    JOINT_LOWER,
    JOINT_UPPER,
    START_CONF,
    TABLE_CENTERS,
    TABLE_NAMES,
    TABLE_SIZE,
    TABLE_THICKNESS,
    TABLE_TOP_Z,
    TABLE_YAWS,
)
from lazytamp.domains.registry import ProblemDocument

TableName = Literal["red", "blue", "green", "purple"]
BlockKind = Literal["block", "blocker"]

# geometric tolerances of the document checks (metres)
REST_TOL = 2e-3  # |bottom of a block - top of its support|
OVERLAP_TOL = 1e-4  # penetration allowed between two objects (touching is fine)
JOINT_TOL = 1e-6


class DocumentError(ValueError):
    """A problem document is invalid; ``field`` is the path of the offending field."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}" if field else message)
        self.field = field
        self.message = message


def tuple_schema(*labels: str) -> dict[str, Any]:
    """JSON-schema hints for a fixed-length tuple of numbers stored as ``tuple[float, ...]``:
    one labelled number per place (an editor draws a small input group); validation is the
    model's own (its messages name the field)."""
    items: list[Any] = [{"type": "number", "title": label} for label in labels]
    return {"prefixItems": items, "minItems": len(labels), "maxItems": len(labels)}


def _finite(values: Sequence[float], what: str) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{what} must be finite numbers, got {list(values)}")


def _length(values: Sequence[float], n: int, what: str) -> None:
    if len(values) != n:
        raise ValueError(f"expected {what} ({n} numbers), got {len(values)}: {list(values)}")


class Table(BaseModel):
    """A table: a box top of ``size`` (x, y in its own frame) and ``thickness``, top face at ``top_z``."""

    model_config = ConfigDict(extra="forbid")

    name: TableName
    center: tuple[float, ...] | None = Field(  # default: this table's place around the arm
        default=None, json_schema_extra=tuple_schema("x", "y")
    )
    yaw: float | None = None  # default: 0 for red/blue, pi/2 for green/purple
    size: tuple[float, ...] = Field(default=TABLE_SIZE, json_schema_extra=tuple_schema("x", "y"))
    thickness: float = Field(default=TABLE_THICKNESS, gt=0)
    top_z: float = Field(default=TABLE_TOP_Z, gt=0)

    @field_validator("size")
    @classmethod
    def _positive_size(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        _length(v, 2, "[x, y] extent of the top")
        _finite(v, "size")
        if min(v) <= 0:
            raise ValueError(f"table size must be positive, got {list(v)}")
        return v

    @field_validator("center")
    @classmethod
    def _center(cls, v: tuple[float, ...] | None) -> tuple[float, ...] | None:
        if v is not None:
            _length(v, 2, "[x, y]")
            _finite(v, "center")
        return v

    @model_validator(mode="after")
    def _defaults(self) -> Table:
        if self.center is None:
            self.center = TABLE_CENTERS[self.name]
        if self.yaw is None:
            self.yaw = TABLE_YAWS[self.name]
        _finite(self.center, "center")
        return self

    @property
    def center_xy(self) -> tuple[float, float]:
        """The centre (x, y) of the top face (filled in by the model check)."""
        assert self.center is not None
        return self.center[0], self.center[1]

    @property
    def yaw_angle(self) -> float:
        """The turn about z (filled in by the model check)."""
        return self.yaw or 0.0

    def to_local(self, x: float, y: float) -> tuple[float, float]:
        """World (x, y) in the table's frame (origin at its centre, axes along its size)."""
        cx, cy = self.center_xy
        c, s = math.cos(self.yaw_angle), math.sin(self.yaw_angle)
        dx, dy = x - cx, y - cy
        return c * dx + s * dy, -s * dx + c * dy

    def contains_xy(self, x: float, y: float, inset: float = 0.0) -> bool:
        """Whether (x, y) lies on the top face, at least ``inset`` inside its edges."""
        lx, ly = self.to_local(x, y)
        return (
            abs(lx) <= self.size[0] / 2 - inset + 1e-9
            and abs(ly) <= self.size[1] / 2 - inset + 1e-9
        )

    def corners(self) -> list[tuple[float, float]]:
        """The top face's corners in world (x, y)."""
        return _rect_corners(*self.center_xy, self.yaw_angle, self.size[0], self.size[1])


class Block(BaseModel):
    """A block or blocker: a box of ``size`` whose centre is at ``pose[:3]``, turned ``pose[3]`` about z."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1)
    kind: BlockKind = "block"
    size: tuple[float, ...] | None = Field(  # default by kind: 0.045 cube / 0.045x0.045x0.10
        default=None, json_schema_extra=tuple_schema("sx", "sy", "sz")
    )
    pose: tuple[float, ...] = Field(
        description="[x, y, z, yaw]: centre and turn about z",
        json_schema_extra=tuple_schema("x", "y", "z", "yaw"),
    )
    color: str | None = None
    home: TableName | None = None

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if v in TABLE_NAMES:
            raise ValueError(f"a block cannot be named like a table ({v!r})")
        if not all(ch.isalnum() or ch in "_-" for ch in v):
            raise ValueError(f"block names use letters, digits, '_' and '-' only, got {v!r}")
        return v

    @field_validator("pose")
    @classmethod
    def _pose(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        _length(v, 4, "[x, y, z, yaw]")
        _finite(v, "pose")
        return v

    @field_validator("size")
    @classmethod
    def _size(cls, v: tuple[float, ...] | None) -> tuple[float, ...] | None:
        if v is not None:
            _length(v, 3, "[sx, sy, sz]")
            _finite(v, "size")
            if min(v) <= 0:
                raise ValueError(f"size must be positive, got {list(v)}")
        return v

    @model_validator(mode="after")
    def _default_size(self) -> Block:
        if self.size is None:
            self.size = BLOCK_SIZE if self.kind == "block" else BLOCKER_SIZE
        return self

    @property
    def dims(self) -> tuple[float, float, float]:
        """The box's extents (filled in by the model check from ``kind`` when not given)."""
        assert self.size is not None
        return self.size[0], self.size[1], self.size[2]

    @property
    def bottom(self) -> float:
        return self.pose[2] - self.dims[2] / 2

    @property
    def top(self) -> float:
        return self.pose[2] + self.dims[2] / 2

    def corners(self) -> list[tuple[float, float]]:
        sx, sy, _ = self.dims
        return _rect_corners(self.pose[0], self.pose[1], self.pose[3], sx, sy)


class Arm(BaseModel):
    model_config = ConfigDict(extra="forbid")

    conf: tuple[float, ...] = Field(
        default=START_CONF, json_schema_extra=tuple_schema(*(f"q{j + 1}" for j in range(7)))
    )

    @field_validator("conf")
    @classmethod
    def _limits(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        _length(v, 7, "7 joint values in radians")
        _finite(v, "conf")
        for j, (q, lo, hi) in enumerate(zip(v, JOINT_LOWER, JOINT_UPPER, strict=True)):
            if q < lo - JOINT_TOL or q > hi + JOINT_TOL:
                raise ValueError(f"joint {j} = {q:.4f} is outside its limits [{lo}, {hi}]")
        return v


def default_tables() -> list[Table]:
    return [Table(name=n) for n in get_args(TableName)]  # the names of TABLE_NAMES, in order


class RearrangementScene(BaseModel):
    """The ``scene`` of a rearrangement problem document."""

    model_config = ConfigDict(extra="forbid")

    tables: list[Table] = Field(default_factory=default_tables)
    blocks: list[Block] = Field(default_factory=list)
    arm: Arm = Field(default_factory=Arm)

    def table(self, name: str) -> Table | None:
        return next((t for t in self.tables if t.name == name), None)

    def block(self, name: str) -> Block | None:
        return next((b for b in self.blocks if b.name == name), None)

    @property
    def table_names(self) -> list[str]:
        return [t.name for t in self.tables]

    @property
    def block_names(self) -> list[str]:
        return [b.name for b in self.blocks]


# ----------------------------------------------------------------------------------- geometry


def _rect_corners(
    x: float, y: float, yaw: float, sx: float, sy: float
) -> list[tuple[float, float]]:
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for ux, uy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        lx, ly = ux * sx / 2, uy * sy / 2
        out.append((x + c * lx - s * ly, y + s * lx + c * ly))
    return out


def _project(corners: list[tuple[float, float]], ax: tuple[float, float]) -> tuple[float, float]:
    d = [px * ax[0] + py * ax[1] for px, py in corners]
    return min(d), max(d)


def rect_overlap_depth(a: list[tuple[float, float]], b: list[tuple[float, float]]) -> float:
    """Penetration depth of two convex quadrilaterals (separating axis test); <= 0 when apart."""
    depth = math.inf
    for poly in (a, b):
        for i in range(4):
            (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % 4]
            ex, ey = x1 - x0, y1 - y0
            n = math.hypot(ex, ey)
            if n == 0:
                continue
            ax = (-ey / n, ex / n)
            amin, amax = _project(a, ax)
            bmin, bmax = _project(b, ax)
            depth = min(depth, min(amax, bmax) - max(amin, bmin))
            if depth <= 0:
                return depth
    return depth


def blocks_interpenetrate(a: Block, b: Block, tol: float = OVERLAP_TOL) -> bool:
    """Whether two upright boxes overlap by more than ``tol`` (touching faces do not count)."""
    z_overlap = min(a.top, b.top) - max(a.bottom, b.bottom)
    if z_overlap <= tol:
        return False
    return rect_overlap_depth(a.corners(), b.corners()) > tol


def support_of(
    block: Block,
    scene: RearrangementScene,
    tol: float = REST_TOL,
    others: Sequence[Block] | None = None,
) -> str | None:
    """The name of what ``block`` rests on: a table whose top face holds the block's centre at the
    right height, or a block whose top face does; None when it is in mid-air."""
    for t in scene.tables:
        if abs(block.bottom - t.top_z) <= tol and t.contains_xy(block.pose[0], block.pose[1]):
            return t.name
    for o in scene.blocks if others is None else others:
        if o.name == block.name:
            continue
        if abs(block.bottom - o.top) <= tol and rect_contains(o, block.pose[0], block.pose[1]):
            return o.name
    return None


def rect_contains(block: Block, x: float, y: float, inset: float = 0.0) -> bool:
    """Whether (x, y) lies over the top face of ``block`` (at least ``inset`` inside its edges)."""
    c, s = math.cos(block.pose[3]), math.sin(block.pose[3])
    dx, dy = x - block.pose[0], y - block.pose[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return (
        abs(lx) <= block.dims[0] / 2 - inset + 1e-9 and abs(ly) <= block.dims[1] / 2 - inset + 1e-9
    )


def supports(scene: RearrangementScene, tol: float = REST_TOL) -> dict[str, str | None]:
    """Which table or block each block rests on (None: in mid-air)."""
    return {b.name: support_of(b, scene, tol) for b in scene.blocks}


def on_facts(scene: RearrangementScene) -> list[list[str]]:
    """The initial ``["on", block, support]`` facts implied by the geometry."""
    return [["on", b, s] for b, s in supports(scene).items() if s is not None]


def base_table(scene: RearrangementScene, name: str) -> str | None:
    """The table at the bottom of the tower that holds block ``name``."""
    sup = supports(scene)
    seen = set()
    cur: str | None = name
    while cur is not None and cur not in TABLE_NAMES and cur not in seen:
        seen.add(cur)
        cur = sup.get(cur)
    return cur if cur in TABLE_NAMES else None


def check_geometry(scene: RearrangementScene, prefix: str = "scene") -> None:
    """Raise ``DocumentError`` for the first geometric fault of ``scene``."""
    names = [t.name for t in scene.tables]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise DocumentError(f"{prefix}.tables[{i}].name", f"table {n!r} appears twice")
    seen: dict[str, int] = {}
    for i, b in enumerate(scene.blocks):
        if b.name in seen:
            raise DocumentError(
                f"{prefix}.blocks[{i}].name",
                f"block {b.name!r} appears twice (also blocks[{seen[b.name]}])",
            )
        seen[b.name] = i
        if b.home is not None and b.home not in names:
            raise DocumentError(
                f"{prefix}.blocks[{i}].home", f"no table named {b.home!r} in the scene"
            )
    for i, b in enumerate(scene.blocks):
        for t in scene.tables:
            # a block must not sink into a table top
            below = t.top_z - t.thickness
            if b.bottom < t.top_z - OVERLAP_TOL and b.top > below + OVERLAP_TOL:
                if rect_overlap_depth(b.corners(), t.corners()) > OVERLAP_TOL:
                    raise DocumentError(
                        f"{prefix}.blocks[{i}].pose",
                        f"block {b.name!r} interpenetrates table {t.name!r} "
                        f"(bottom at z={b.bottom:.3f}, top face at z={t.top_z:.3f})",
                    )
        for j in range(i):
            o = scene.blocks[j]
            if blocks_interpenetrate(b, o):
                raise DocumentError(
                    f"{prefix}.blocks[{i}].pose",
                    f"block {b.name!r} interpenetrates block {o.name!r} (blocks[{j}])",
                )
    for i, b in enumerate(scene.blocks):
        if support_of(b, scene) is None:
            raise DocumentError(
                f"{prefix}.blocks[{i}].pose",
                f"a block must rest on a table or a block (bottom of {b.name!r} at z={b.bottom:.3f}, "
                f"centre at x={b.pose[0]:.3f}, y={b.pose[1]:.3f})",
            )
    # no cycles are possible: a support's top is strictly below the block's bottom


def _pydantic_path(loc: Sequence[int | str], prefix: str) -> str:
    out = prefix
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out = f"{out}.{part}" if out else str(part)
    return out


def format_validation_error(exc: ValidationError, prefix: str = "") -> str:
    """One line per error: ``field.path[2].sub: message``."""
    lines = []
    for err in exc.errors():
        msg = err["msg"].removeprefix("Value error, ")
        lines.append(f"{_pydantic_path(err['loc'], prefix)}: {msg}")
    return "; ".join(lines)


def parse_fields(data: Any, prefix: str = "scene") -> RearrangementScene:
    """Validate a scene's fields (not its geometry); ``DocumentError`` naming the field."""
    try:
        return RearrangementScene.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise DocumentError(
            _pydantic_path(first["loc"], prefix), first["msg"].removeprefix("Value error, ")
        ) from None


def parse_scene(data: Any, prefix: str = "scene") -> RearrangementScene:
    """Validate a scene's fields and geometry; ``DocumentError`` naming the field otherwise."""
    scene = parse_fields(data, prefix)
    check_geometry(scene, prefix)
    return scene


GOAL_PREDICATES = ("on",)


def check_facts(facts: Sequence[Sequence[str]], scene: RearrangementScene, field: str) -> None:
    """Facts must be ``["on", block, table_or_block]`` over objects of the scene."""
    blocks, tables = set(scene.block_names), set(scene.table_names)
    for i, fact in enumerate(facts):
        where = f"{field}[{i}]"
        if len(fact) == 0 or fact[0] not in GOAL_PREDICATES:
            raise DocumentError(
                where,
                f"unknown predicate {fact[0] if fact else None!r}; use ['on', block, support]",
            )
        if len(fact) != 3:
            raise DocumentError(
                where, f"'on' takes 2 arguments (block, table or block), got {len(fact) - 1}"
            )
        _, top, below = fact
        if top not in blocks:
            raise DocumentError(where, f"{top!r} is not a block of the scene")
        if below not in blocks and below not in tables:
            raise DocumentError(where, f"{below!r} is neither a table nor a block of the scene")
        if top == below:
            raise DocumentError(where, f"a block cannot be on itself ({top!r})")
    tops: dict[str, int] = {}
    unders: dict[str, int] = {}
    for i, (_, top, below) in enumerate(facts):
        if top in tops and facts[tops[top]][2] != below:
            raise DocumentError(f"{field}[{i}]", f"{top!r} cannot be on two supports")
        tops[top] = i
        if below in blocks:
            if below in unders and facts[unders[below]][1] != top:
                raise DocumentError(f"{field}[{i}]", f"two blocks cannot be on block {below!r}")
            unders[below] = i


def check_problem(doc: ProblemDocument) -> tuple[ProblemDocument, RearrangementScene]:
    """Validate a rearrangement ``ProblemDocument``: domain, scene, init and goal facts."""
    if doc.domain != "rearrangement":
        raise DocumentError("domain", f"expected 'rearrangement', got {doc.domain!r}")
    scene = parse_scene(doc.scene, "scene")
    check_facts(doc.init, scene, "init")
    check_facts(doc.goal, scene, "goal")
    geometric = {(b, s) for _, b, s in on_facts(scene)}
    for i, (_, top, below) in enumerate(doc.init):
        if (top, below) not in geometric:
            raise DocumentError(
                f"init[{i}]", f"['on', {top!r}, {below!r}] contradicts the scene's geometry"
            )
    return doc, scene


def load_problem(data: dict[str, Any]) -> tuple[ProblemDocument, RearrangementScene]:
    """Envelope + scene validation of a JSON object; ``DocumentError`` names the field."""
    try:
        doc = ProblemDocument.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise DocumentError(
            _pydantic_path(first["loc"], ""), first["msg"].removeprefix("Value error, ")
        ) from None
    return check_problem(doc)


def make_document(
    scene: RearrangementScene,
    goal: list[list[str]],
    *,
    name: str = "problem",
    family: str | None = None,
    split: Literal["train", "test"] | None = None,
    seed: int | None = None,
) -> ProblemDocument:
    """A ``ProblemDocument`` of domain 'rearrangement' holding ``scene`` (JSON-safe)."""
    return ProblemDocument(
        domain="rearrangement",
        name=name,
        family=family,
        split=split,
        seed=seed,
        scene=scene.model_dump(mode="json"),
        init=[],
        goal=goal,
    )
