"""Putting one block of a rearrangement scene on a support, for a problem editor: on a table at
the free spot nearest the table's centre (a grid over the top face, inset so a block of any yaw
stays on it, no interpenetration with the other objects), or centred on top of another block
(paper, Section "Experimental Results": blocks and blockers rest on the four tables or on each
other).  The result is a scene the document check (``document.check_geometry``) accepts for
this block, or a ``DocumentError`` naming ``scene.blocks[i].<field>``.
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
