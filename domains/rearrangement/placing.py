"""Putting one block of a rearrangement scene on a support, for a problem editor: on a table at
the free spot nearest the table's centre (a grid over the top face, inset so a block of any yaw
stays on it, no interpenetration with the other objects), or centred on top of another block
(paper, Section "Experimental Results": blocks and blockers rest on the four tables or on each
other).  The result is a scene the document check (``document.check_geometry``) accepts for
this block, or a ``DocumentError`` naming ``scene.blocks[i].<field>``.

A 3-D view poses a block by dragging it (``place_block_at``): the block stands at the point it
was dropped, turned about z only, on the highest table or block whose top face holds that
point; a drop over no support, onto an overlap with another object, or of a block that carries
another is refused.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

from lazytamp.domains.rearrangement.constants import MIN_SPACING
from lazytamp.domains.rearrangement.document import (
    Block,
    DocumentError,
    RearrangementScene,
    Table,
    blocks_interpenetrate,
    check_geometry,
    rect_contains,
    support_of,
)

GRID_STEP = MIN_SPACING / 2  # spacing of the candidate centres on a table top (metres)


def _grid(table: Table, inset: float) -> Iterator[tuple[float, float]]:
    """Candidate centres on ``table``'s top, nearest its centre first."""
    hx, hy = table.size[0] / 2 - inset, table.size[1] / 2 - inset
    nx, ny = max(0, int(hx / GRID_STEP)), max(0, int(hy / GRID_STEP))
    local = [(i * GRID_STEP, j * GRID_STEP) for i in range(-nx, nx + 1) for j in range(-ny, ny + 1)]
    local.sort(key=lambda p: (math.hypot(*p), p))
    cx, cy = table.center_xy
    c, s = math.cos(table.yaw_angle), math.sin(table.yaw_angle)
    for lx, ly in local:
        yield cx + c * lx - s * ly, cy + s * lx + c * ly


def _on_table(block: Block, table: Table, others: list[Block]) -> Block | None:
    sx, sy, sz = block.dims
    inset = math.hypot(sx, sy) / 2
    z = table.top_z + sz / 2
    for x, y in _grid(table, inset):
        moved = block.model_copy(update={"pose": (x, y, z, block.pose[3])})
        if not any(blocks_interpenetrate(moved, o) for o in others):
            return moved
    return None


def place_block(
    scene: RearrangementScene, name: str, support: str, field: str = "support"
) -> RearrangementScene:
    """``scene`` with block ``name`` resting on the table or block ``support``."""
    index = next((i for i, b in enumerate(scene.blocks) if b.name == name), None)
    if index is None:
        raise DocumentError("object", f"no block named {name!r} in the scene")
    where = f"scene.blocks[{index}].{field}"
    block = scene.blocks[index]
    others = [b for b in scene.blocks if b.name != name]
    table = scene.table(support)
    lower = scene.block(support)
    if table is not None:
        moved = _on_table(block, table, others)
        if moved is None:
            raise DocumentError(where, f"no free place for {name!r} on table {support!r}")
    elif lower is not None and support != name:
        z = lower.top + block.dims[2] / 2
        moved = block.model_copy(update={"pose": (lower.pose[0], lower.pose[1], z, lower.pose[3])})
        if any(blocks_interpenetrate(moved, o) for o in others):
            raise DocumentError(where, f"block {support!r} already carries another block")
    else:
        raise DocumentError(where, f"{support!r} is neither a table nor another block")
    blocks = [moved if i == index else b for i, b in enumerate(scene.blocks)]
    return scene.model_copy(update={"blocks": blocks})


def _support_under(
    scene: RearrangementScene, others: list[Block], x: float, y: float
) -> tuple[str, float] | None:
    """The highest table or block (of ``others``) whose top face holds ``(x, y)``: its name
    and the height of that face."""
    found: list[tuple[float, str]] = [
        (t.top_z, t.name) for t in scene.tables if t.contains_xy(x, y)
    ]
    found += [(o.top, o.name) for o in others if rect_contains(o, x, y)]
    if not found:
        return None
    top, name = max(found)
    return name, top


def place_block_at(
    scene: RearrangementScene, name: str, x: float, y: float, yaw: float, field: str = "pose"
) -> RearrangementScene:
    """``scene`` with block ``name`` at ``(x, y)`` turned ``yaw`` (wrapped to [-pi, pi)) about
    z, resting on the support under that point."""
    index = next((i for i, b in enumerate(scene.blocks) if b.name == name), None)
    if index is None:
        raise DocumentError("object", f"no block named {name!r} in the scene")
    where = f"scene.blocks[{index}].{field}"
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise DocumentError(where, f"{name!r} cannot stand at x={x}, y={y}, yaw={yaw}")
    block = scene.blocks[index]
    others = [b for b in scene.blocks if b.name != name]
    carried = [o.name for o in others if support_of(o, scene) == name]
    if carried:
        raise DocumentError(where, f"{carried[0]!r} rests on {name!r}: move {carried[0]!r} first")
    under = _support_under(scene, others, x, y)
    if under is None:
        raise DocumentError(
            where, f"{name!r} at x={x:.3f}, y={y:.3f} would stand on no table or block"
        )
    support, top = under
    yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
    moved = block.model_copy(update={"pose": (x, y, top + block.dims[2] / 2, yaw)})
    hit = next((o for o in others if blocks_interpenetrate(moved, o)), None)
    if hit is not None:
        raise DocumentError(where, f"{name!r} on {support!r} would overlap {hit.name!r}")
    blocks = [moved if i == index else b for i, b in enumerate(scene.blocks)]
    placed = scene.model_copy(update={"blocks": blocks})
    check_geometry(placed)
    return placed
