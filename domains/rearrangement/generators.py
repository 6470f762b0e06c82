"""The five problem families of the paper's experiments (Section "Experimental Results",
"Problem Types"): Random, Clutter, Stacking, Sorting and Distractors, each with its train and
test distribution (Distractors: test only; the paper never trains on it).  Train problems have
few objects and goals, test problems more (the sizes are in each family's docstring).
Start positions are Poisson-disc samples (dart throwing with minimum spacing ``MIN_SPACING``,
a block footprint's diagonal) on each table top, inset so a block of any yaw stays on the top,
and points farther than ``REACH_LIMIT`` from the arm base (horizontally) are rejected; yaws are
uniform in [0, 2 pi).  Clutter keeps each block's blockers clustered around it.  Start towers
(Stacking) stand nearer the base (``tower_reach``) so that their top block stays graspable.

Problem ``i`` of ``generate(family, split, count, seed)`` is ``generate_problem(family, split,
seed + i)``: its document records that seed, and its random stream is
``numpy.random.default_rng([seed + i, family, split])``, so splits and families never share one.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Literal, TypedDict, Unpack, cast

import numpy as np

from lazytamp.domains.rearrangement.constants import (
    BLOCK_SIZE,
    BLOCKER_SIZE,
    GRASP_BACKOFF,
    MIN_SPACING,
    REACH_LIMIT,
    TABLE_NAMES,
    TABLE_TOP_Z,
)
from lazytamp.domains.rearrangement.document import (
    Block,
    BlockKind,
    RearrangementScene,
    Table,
    TableName,
    check_geometry,
    default_tables,
    make_document,
)
from lazytamp.domains.registry import ProblemDocument

Split = Literal["train", "test"]
Goal = list[list[str]]

# inset of Poisson-disc points from a table's edges: half a footprint diagonal, plus a margin
EDGE_INSET = BLOCK_SIZE[0] * math.sqrt(2) / 2 + 0.004


# A start tower's top block must stay graspable: its pre-grasp point (GRASP_BACKOFF above the
# block's centre) within TOWER_REACH of the Panda's shoulder joint.  Measured with plain IK to a
# top grasp: the far reach shrinks from 0.7 m for a single block to about 0.5 m for a tower of 7.
SHOULDER_Z = 0.333
TOWER_REACH = 0.64


def tower_reach(height: int) -> float:
    """The largest horizontal distance from the base of a start tower of ``height`` blocks."""
    if height <= 1:
        return REACH_LIMIT
    top = TABLE_TOP_Z + BLOCK_SIZE[2] * (height - 0.5) + GRASP_BACKOFF
    dz = top - SHOULDER_Z
    return min(REACH_LIMIT, math.sqrt(max(0.0, TOWER_REACH**2 - dz**2)))


class GenerationError(RuntimeError):
    pass


class BlockExtras(TypedDict, total=False):
    """What a generated block may carry beyond its kind, size and pose."""

    color: str | None
    home: TableName | None


@dataclass
class _Layout:
    """Incremental scene building: the tables, the objects placed so far and their (x, y) points."""

    rng: np.random.Generator
    tables: dict[str, Table] = field(default_factory=lambda: {t.name: t for t in default_tables()})
    blocks: list[Block] = field(default_factory=list)
    points: dict[str, list[tuple[float, float]]] = field(
        default_factory=lambda: {n: [] for n in TABLE_NAMES}
    )

    def yaw(self) -> float:
        return float(self.rng.uniform(0.0, 2 * math.pi))

    def _valid(self, table: str, x: float, y: float, reach: float = REACH_LIMIT) -> bool:
        if math.hypot(x, y) > reach:
            return False
        if not self.tables[table].contains_xy(x, y, EDGE_INSET):
            return False
        return all(math.hypot(x - px, y - py) >= MIN_SPACING for px, py in self.points[table])

    def sample_point(
        self,
        table: str,
        around: tuple[float, float] | None = None,
        radius: tuple[float, float] = (MIN_SPACING, 1.6 * MIN_SPACING),
        attempts: int = 400,
        reach: float = REACH_LIMIT,
    ) -> tuple[float, float] | None:
        """A dart-throwing Poisson-disc point on ``table`` (optionally in an annulus ``around``)."""
        t = self.tables[table]
        hx, hy = t.size[0] / 2 - EDGE_INSET, t.size[1] / 2 - EDGE_INSET
        c, s = math.cos(t.yaw_angle), math.sin(t.yaw_angle)
        cx, cy = t.center_xy
        for _ in range(attempts):
            if around is None:
                lx, ly = self.rng.uniform(-hx, hx), self.rng.uniform(-hy, hy)
                x, y = cx + c * lx - s * ly, cy + s * lx + c * ly
            else:
                r = self.rng.uniform(*radius)
                a = self.rng.uniform(0, 2 * math.pi)
                x, y = around[0] + r * math.cos(a), around[1] + r * math.sin(a)
            x, y = float(x), float(y)
            if self._valid(table, x, y, reach):
                return x, y
        return None

    def put_on_table(
        self,
        name: str,
        kind: BlockKind,
        table: str,
        xy: tuple[float, float],
        **extra: Unpack[BlockExtras],
    ) -> Block:
        size = BLOCK_SIZE if kind == "block" else BLOCKER_SIZE
        z = self.tables[table].top_z + size[2] / 2
        b = Block(name=name, kind=kind, size=size, pose=(xy[0], xy[1], z, self.yaw()), **extra)
        self.blocks.append(b)
        self.points[table].append(xy)
        return b

    def put_on_block(self, name: str, lower: Block, **extra: Unpack[BlockExtras]) -> Block:
        size = BLOCK_SIZE
        z = lower.top + size[2] / 2
        b = Block(
            name=name,
            kind="block",
            size=size,
            pose=(lower.pose[0], lower.pose[1], z, self.yaw()),
            **extra,
        )
        self.blocks.append(b)
        return b

    def place_flat(
        self,
        name: str,
        kind: BlockKind,
        tables: Sequence[str],
        reach: float = REACH_LIMIT,
        **extra: Unpack[BlockExtras],
    ) -> tuple[Block, str]:
        """Put an object at a Poisson-disc point of one of ``tables`` (tried in random order)."""
        order = list(tables)
        self.rng.shuffle(order)
        for table in order:
            xy = self.sample_point(table, reach=reach)
            if xy is not None:
                return self.put_on_table(name, kind, table, xy, **extra), table
        raise GenerationError(f"no room for {name} on {', '.join(tables)}")

    def scene(self) -> RearrangementScene:
        return RearrangementScene(tables=list(self.tables.values()), blocks=list(self.blocks))


def _block_names(n: int) -> list[str]:
    return [f"b{i + 1}" for i in range(n)]


def _blocker_names(n: int) -> list[str]:
    return [f"x{i + 1}" for i in range(n)]


def _tower_goal(blocks: Sequence[str], table: str) -> Goal:
    goal = [["on", blocks[0], table]]
    goal += [["on", blocks[k], blocks[k - 1]] for k in range(1, len(blocks))]
    return goal


def _random_tower_goal(
    lay: _Layout, blocks: list[str], start_table: dict[str, str], height: int
) -> Goal:
    """A tower of ``height`` distinct random blocks on a random table; a single block goes to a
    table other than its start table, so that no goal holds initially."""
    chosen = [str(b) for b in lay.rng.permutation(blocks)[:height]]
    tables = list(TABLE_NAMES)
    if height == 1:
        tables = [t for t in tables if t != start_table[chosen[0]]]
    table = str(lay.rng.choice(tables))
    return _tower_goal(chosen, table)


class FamilyGenerator:
    """A problem family: ``sample(rng, split)`` returns a scene and a goal."""

    name: str = ""
    splits: tuple[Split, ...] = ("train", "test")
    family_id: int = 0

    def sample(
        self, rng: np.random.Generator, split: Split, seed: int
    ) -> tuple[RearrangementScene, Goal]:
        raise NotImplementedError


class RandomFamily(FamilyGenerator):
    """Random: train blocks 1..6, test 2..7; blockers 0..6; all start on tables (towers of
    height 1) on any of the four tables; goal a tower of height 1..blocks."""

    name = "random"
    family_id = 1

    def sample(
        self, rng: np.random.Generator, split: Split, seed: int
    ) -> tuple[RearrangementScene, Goal]:
        n = int(rng.integers(1, 7)) if split == "train" else int(rng.integers(2, 8))
        m = int(rng.integers(0, 7))
        lay = _Layout(rng)
        start: dict[str, str] = {}
        for b in _block_names(n):
            start[b] = lay.place_flat(b, "block", TABLE_NAMES)[1]
        for x in _blocker_names(m):
            lay.place_flat(x, "blocker", TABLE_NAMES)
        height = int(rng.integers(1, n + 1))
        return lay.scene(), _random_tower_goal(lay, _block_names(n), start, height)


class ClutterFamily(FamilyGenerator):
    """Clutter: train blocks 2..5, test 2..6; blockers = 2 x blocks, each block's two blockers
    clustered right around it (annulus of 1 to 1.6 spacings) so that they obstruct its grasps;
    goal a tower of height 1..blocks."""

    name = "clutter"
    family_id = 2

    def sample(
        self, rng: np.random.Generator, split: Split, seed: int
    ) -> tuple[RearrangementScene, Goal]:
        n = int(rng.integers(2, 6)) if split == "train" else int(rng.integers(2, 7))
        lay = _Layout(rng)
        start: dict[str, str] = {}
        blockers = iter(_blocker_names(2 * n))
        for b in _block_names(n):
            for _ in range(50):  # a centre with room for both blockers around it
                block, table = lay.place_flat(b, "block", TABLE_NAMES)
                pts = []
                for _k in range(2):
                    xy = lay.sample_point(
                        table, around=(block.pose[0], block.pose[1]), attempts=200
                    )
                    if xy is None:
                        break
                    pts.append(xy)
                    lay.points[table].append(xy)
                for xy in pts:
                    lay.points[table].remove(xy)
                if len(pts) == 2:
                    break
                lay.blocks.pop()
                lay.points[table].pop()
            else:
                raise GenerationError(f"no clustered placement for {b}")
            start[b] = table
            for xy in pts:
                lay.put_on_table(next(blockers), "blocker", table, xy)
        height = int(rng.integers(1, n + 1))
        return lay.scene(), _random_tower_goal(lay, _block_names(n), start, height)


class StackingFamily(FamilyGenerator):
    """Stacking: train blocks 2..4, test 2..7; no blockers; problems with an even seed start as one
    tower, odd ones flat; goal one tower of all blocks (another order or table than the start)."""

    name = "stacking"
    family_id = 3

    def sample(
        self, rng: np.random.Generator, split: Split, seed: int
    ) -> tuple[RearrangementScene, Goal]:
        n = int(rng.integers(2, 5)) if split == "train" else int(rng.integers(2, 8))
        names = _block_names(n)
        lay = _Layout(rng)
        tower_start = seed % 2 == 0
        start_tower: list[str] = []
        start_table = ""
        if tower_start:
            order = [str(b) for b in rng.permutation(names)]
            reach = tower_reach(n)
            bottom, start_table = lay.place_flat(order[0], "block", TABLE_NAMES, reach=reach)
            lower = bottom
            for b in order[1:]:
                lower = lay.put_on_block(b, lower)
            start_tower = order
        else:
            for b in names:
                lay.place_flat(b, "block", TABLE_NAMES)
        while True:
            goal_order = [str(b) for b in rng.permutation(names)]
            table = str(rng.choice(TABLE_NAMES))
            if not (tower_start and goal_order == start_tower and table == start_table):
                break
        return lay.scene(), _tower_goal(goal_order, table)


class SortingFamily(FamilyGenerator):
    """Sorting: train blocks 2..7 (17 consecutive seeds per size), test 2..10 (12 per size); half
    red, half green (an odd block's colour at random); the blocks and as many blockers start on the
    blue and purple tables; goal: red blocks on the red table, green ones on the green table, every
    blocker back on its own start table (its ``home``)."""

    name = "sorting"
    family_id = 4

    def sample(
        self, rng: np.random.Generator, split: Split, seed: int
    ) -> tuple[RearrangementScene, Goal]:
        sizes, per = (range(2, 8), 17) if split == "train" else (range(2, 11), 12)
        n = sizes[(seed // per) % len(sizes)]
        n_red = n // 2 + (int(rng.integers(0, 2)) if n % 2 else 0)
        red: TableName = "red"
        green: TableName = "green"
        colours = [red] * n_red + [green] * (n - n_red)
        rng.shuffle(colours)
        lay = _Layout(rng)
        goal: Goal = []
        start_tables = ("blue", "purple")
        for b, colour in zip(_block_names(n), colours, strict=True):
            lay.place_flat(b, "block", start_tables, color=colour, home=colour)
            goal.append(["on", b, colour])
        for x in _blocker_names(n):
            _, table = lay.place_flat(x, "blocker", start_tables)
            lay.blocks[-1].home = cast(TableName, table)  # one of start_tables
            goal.append(["on", x, table])
        return lay.scene(), goal


class DistractorsFamily(FamilyGenerator):
    """Distractors (test only): blocks 2..3 start on the red and blue tables, 10..50 blockers on the
    green and purple tables; goal a tower of two blocks on the red or blue table."""

    name = "distractors"
    splits = ("test",)
    family_id = 5

    def sample(
        self, rng: np.random.Generator, split: Split, seed: int
    ) -> tuple[RearrangementScene, Goal]:
        n = int(rng.integers(2, 4))
        m = int(rng.integers(10, 51))
        lay = _Layout(rng)
        for b in _block_names(n):
            lay.place_flat(b, "block", ("red", "blue"))
        for x in _blocker_names(m):
            lay.place_flat(x, "blocker", ("green", "purple"))
        pair = [str(b) for b in rng.permutation(_block_names(n))[:2]]
        return lay.scene(), _tower_goal(pair, str(rng.choice(["red", "blue"])))


GENERATORS: dict[str, FamilyGenerator] = {
    g.name: g
    for g in (
        RandomFamily(),
        ClutterFamily(),
        StackingFamily(),
        SortingFamily(),
        DistractorsFamily(),
    )
}
FAMILIES: tuple[str, ...] = tuple(GENERATORS)
_SPLIT_ID = {"train": 1, "test": 2}


def _family(family: str, split: str) -> FamilyGenerator:
    if family not in GENERATORS:
        raise ValueError(f"unknown family {family!r}; known: {', '.join(FAMILIES)}")
    gen = GENERATORS[family]
    if split not in gen.splits:
        raise ValueError(
            f"family {family!r} has no {split!r} split (splits: {', '.join(gen.splits)})"
        )
    return gen


def generate_problem(family: str, split: str, seed: int) -> ProblemDocument:
    """One problem of ``family`` / ``split`` from ``seed`` (reproducible; geometrically valid)."""
    gen = _family(family, split)
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    rng = np.random.default_rng([seed, gen.family_id, _SPLIT_ID[split]])
    checked_split: Split = "train" if split == "train" else "test"  # one of gen.splits
    for _ in range(20):
        try:
            scene, goal = gen.sample(rng, checked_split, seed)
            break
        except GenerationError:
            continue
    else:
        raise GenerationError(f"{family}/{split} seed {seed}: no valid placement found")
    check_geometry(scene)
    return make_document(
        scene,
        goal,
        name=f"{family}-{split}-{seed:04d}",
        family=family,
        split=checked_split,
        seed=seed,
    )


def iter_problems(family: str, split: str, count: int, seed: int) -> Iterator[ProblemDocument]:
    """Problems ``seed, seed + 1, ..., seed + count - 1`` of ``family`` / ``split`` (lazily; the
    arguments are checked at once)."""
    _family(family, split)
    if count < 0:
        raise ValueError(f"count must be >= 0, got {count}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    return (generate_problem(family, split, seed + i) for i in range(count))


def generate(family: str, split: str, count: int, seed: int) -> list[ProblemDocument]:
    """``count`` seeded problems (the ``DomainPlugin.generate`` of the rearrangement domain)."""
    return list(iter_problems(family, split, count, seed))
