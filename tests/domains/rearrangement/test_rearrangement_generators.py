"""The five problem generators: counts, sizes, tables, per-family distributions, reproducible
seeds, and the geometric validity of every generated scene (checked here independently of the
document module, with pybullet's own box-box contacts)."""

from __future__ import annotations

import math
from collections import Counter
from types import SimpleNamespace

import pybullet as pb
import pytest

from lazytamp.domains.rearrangement.constants import (
    BLOCK_SIZE,
    BLOCKER_SIZE,
    REACH_LIMIT,
    TABLE_NAMES,
    TABLE_TOP_Z,
)
from lazytamp.domains.rearrangement.document import check_problem, supports
from lazytamp.domains.rearrangement.generators import (
    FAMILIES,
    GENERATORS,
    generate,
    generate_problem,
)
from lazytamp.server.cli import main

SPLITS = [(f, s) for f in FAMILIES for s in GENERATORS[f].splits]


def _scenes(family: str, split: str, count: int = 100, seed: int = 0):
    return [check_problem(d) for d in generate(family, split, count, seed)]


def _counts(scene):
    n = sum(b.kind == "block" for b in scene.blocks)
    return n, len(scene.blocks) - n


def test_counts_names_and_envelope():
    docs = generate("random", "test", 7, 3)
    assert len(docs) == 7
    assert [d.seed for d in docs] == list(range(3, 10))
    assert len({d.name for d in docs}) == 7
    assert all(
        d.domain == "rearrangement" and d.family == "random" and d.split == "test" for d in docs
    )
    assert generate("random", "test", 0, 0) == []


def test_sizes_and_tables():
    for family, split in SPLITS:
        for _, scene in _scenes(family, split, 5):
            assert scene.table_names == list(TABLE_NAMES)
            for b in scene.blocks:
                assert b.size == (BLOCK_SIZE if b.kind == "block" else BLOCKER_SIZE)
                assert b.name.startswith("b" if b.kind == "block" else "x")


def test_bad_family_and_split():
    with pytest.raises(ValueError, match="unknown family 'towers'"):
        generate("towers", "train", 1, 0)
    with pytest.raises(ValueError, match="no 'train' split"):
        generate("distractors", "train", 1, 0)


def test_seeds_reproduce_and_differ():
    for family, split in SPLITS:
        a = [d.model_dump_json() for d in generate(family, split, 3, 11)]
        b = [d.model_dump_json() for d in generate(family, split, 3, 11)]
        assert a == b
        assert generate_problem(family, split, 12).model_dump_json() == a[1]
        c = generate_problem(family, split, 500)
        assert c.scene != generate_problem(family, split, 11).scene
    # the splits draw from different streams
    assert (
        generate_problem("random", "train", 4).scene != generate_problem("random", "test", 4).scene
    )


def _goal_towers(goal):
    """Goal 'on' facts as towers: list of [table, b_bottom, ..., b_top]."""
    under = {top: below for _, top, below in goal}
    bottoms = [b for b, s in under.items() if s in TABLE_NAMES]
    towers = []
    for b in bottoms:
        tower = [under[b], b]
        above = {v: k for k, v in under.items()}
        while tower[-1] in above:
            tower.append(above[tower[-1]])
        towers.append(tower)
    assert sum(len(t) - 1 for t in towers) == len(goal), "goal is not a set of towers on tables"
    return towers


def _goal_holds(doc, scene) -> bool:
    sup = supports(scene)
    return all(sup[top] == below for _, top, below in doc.goal)


@pytest.mark.parametrize("split", ["train", "test"])
def test_random_distribution(split):
    lo, hi = (1, 6) if split == "train" else (2, 7)
    problems = _scenes("random", split)
    blocks = Counter(_counts(s)[0] for _, s in problems)
    blockers = Counter(_counts(s)[1] for _, s in problems)
    assert set(blocks) == set(range(lo, hi + 1))
    assert set(blockers) == set(range(0, 7))
    heights = set()
    for doc, scene in problems:
        assert all(s in TABLE_NAMES for s in supports(scene).values())  # towers of height 1
        (tower,) = _goal_towers(doc.goal)
        heights.add(len(tower) - 1)
        assert len(tower) - 1 <= _counts(scene)[0]
        assert not _goal_holds(doc, scene)
    assert heights == set(range(1, hi + 1))
    used = Counter(supports(s)[b.name] for _, s in problems for b in s.blocks)
    assert set(used) == set(TABLE_NAMES)


@pytest.mark.parametrize("split", ["train", "test"])
def test_clutter_distribution(split):
    hi = 5 if split == "train" else 6
    problems = _scenes("clutter", split)
    assert {_counts(s)[0] for _, s in problems} == set(range(2, hi + 1))
    for doc, scene in problems:
        n, m = _counts(scene)
        assert m == 2 * n
        blockers = [b for b in scene.blocks if b.kind == "blocker"]
        for b in scene.blocks:
            if b.kind != "block":
                continue
            near = [x for x in blockers if math.dist(x.pose[:2], b.pose[:2]) <= 0.11]
            assert len(near) >= 2, f"{doc.name}: {b.name} is not clustered with two blockers"
        _goal_towers(doc.goal)
        assert not _goal_holds(doc, scene)


@pytest.mark.parametrize("split", ["train", "test"])
def test_stacking_distribution(split):
    hi = 4 if split == "train" else 7
    problems = _scenes("stacking", split)
    assert {_counts(s)[0] for _, s in problems} == set(range(2, hi + 1))
    for doc, scene in problems:
        n, m = _counts(scene)
        assert m == 0
        sup = supports(scene)
        on_tables = sum(s in TABLE_NAMES for s in sup.values())
        if doc.seed % 2 == 0:
            assert on_tables == 1  # one start tower
            top = max(scene.blocks, key=lambda b: b.pose[2])
            # its top block's pre-grasp point stays within the arm's reach from the shoulder
            pre = (top.pose[0], top.pose[1], top.pose[2] + 0.07)
            assert math.dist(pre, (0.0, 0.0, 0.333)) <= 0.64 + 1e-9 or n == 1, doc.name
        else:
            assert on_tables == n  # flat
        (tower,) = _goal_towers(doc.goal)
        assert len(tower) - 1 == n
        assert not _goal_holds(doc, scene)


@pytest.mark.parametrize(
    ("split", "sizes", "per"), [("train", range(2, 8), 17), ("test", range(2, 11), 12)]
)
def test_sorting_distribution(split, sizes, per):
    problems = _scenes("sorting", split, len(sizes) * per)
    assert Counter(_counts(s)[0] for _, s in problems) == {n: per for n in sizes}
    for doc, scene in problems:
        n, m = _counts(scene)
        assert m == n
        colours = Counter(b.color for b in scene.blocks if b.kind == "block")
        assert (
            abs(colours["red"] - colours["green"]) <= 1 and colours["red"] + colours["green"] == n
        )
        sup = supports(scene)
        assert set(sup.values()) <= {"blue", "purple"}
        goal = {top: below for _, top, below in doc.goal}
        assert len(goal) == 2 * n
        for b in scene.blocks:
            if b.kind == "block":
                assert goal[b.name] == b.color == b.home
            else:
                assert goal[b.name] == sup[b.name] == b.home


def test_distractors_distribution():
    problems = _scenes("distractors", "test")
    assert {_counts(s)[0] for _, s in problems} == {2, 3}
    blockers = [_counts(s)[1] for _, s in problems]
    assert (
        min(blockers) >= 10 and max(blockers) <= 50 and max(blockers) >= 45 and min(blockers) <= 14
    )
    for doc, scene in problems:
        sup = supports(scene)
        for b in scene.blocks:
            allowed = {"red", "blue"} if b.kind == "block" else {"green", "purple"}
            assert sup[b.name] in allowed
        (tower,) = _goal_towers(doc.goal)
        assert len(tower) == 3 and tower[0] in ("red", "blue")


def _independent_validity(doc, scene, cid) -> None:
    """No interpenetration (pybullet box contacts), every object resting on a table top or a
    block top, footprints on the table, start poses within reach."""
    pb.resetSimulation(physicsClientId=cid)
    bodies = {}
    for t in scene.tables:
        shape = pb.createCollisionShape(
            pb.GEOM_BOX,
            halfExtents=[t.size[0] / 2, t.size[1] / 2, t.thickness / 2],
            physicsClientId=cid,
        )
        q = pb.getQuaternionFromEuler([0, 0, t.yaw])
        body = pb.createMultiBody(
            0,
            shape,
            basePosition=[*t.center, t.top_z - t.thickness / 2],
            baseOrientation=q,
            physicsClientId=cid,
        )
        bodies[body] = t.name
    for b in scene.blocks:
        shape = pb.createCollisionShape(
            pb.GEOM_BOX, halfExtents=[s / 2 for s in b.size], physicsClientId=cid
        )
        q = pb.getQuaternionFromEuler([0, 0, b.pose[3]])
        body = pb.createMultiBody(
            1.0, shape, basePosition=b.pose[:3], baseOrientation=q, physicsClientId=cid
        )
        bodies[body] = b.name
    pb.performCollisionDetection(physicsClientId=cid)
    for p in pb.getContactPoints(physicsClientId=cid):
        assert p[8] > -1e-4, f"{doc.name}: {bodies[p[1]]} and {bodies[p[2]]} interpenetrate"
    tables = {t.name: t for t in scene.tables}
    for b in scene.blocks:
        assert math.hypot(b.pose[0], b.pose[1]) <= REACH_LIMIT + 1e-9, (
            f"{doc.name}: {b.name} out of reach"
        )
        bottom = b.pose[2] - b.size[2] / 2
        if abs(bottom - TABLE_TOP_Z) < 1e-9:
            t = tables[supports(scene)[b.name]]
            # the whole footprint lies on the top
            c, s = math.cos(t.yaw), math.sin(t.yaw)
            cb, sb = math.cos(b.pose[3]), math.sin(b.pose[3])
            for ux in (-1, 1):
                for uy in (-1, 1):
                    x = b.pose[0] + cb * ux * b.size[0] / 2 - sb * uy * b.size[1] / 2
                    y = b.pose[1] + sb * ux * b.size[0] / 2 + cb * uy * b.size[1] / 2
                    lx = c * (x - t.center[0]) + s * (y - t.center[1])
                    ly = -s * (x - t.center[0]) + c * (y - t.center[1])
                    assert abs(lx) <= t.size[0] / 2 and abs(ly) <= t.size[1] / 2, (
                        f"{doc.name}: {b.name} overhangs"
                    )
        else:
            lower = [
                o
                for o in scene.blocks
                if o is not b
                and abs(o.pose[2] + o.size[2] / 2 - bottom) < 1e-9
                and math.dist(o.pose[:2], b.pose[:2]) < 1e-9
            ]
            assert len(lower) == 1, (
                f"{doc.name}: {b.name} is neither on a table nor centred on a block"
            )


@pytest.mark.parametrize(("family", "split"), SPLITS)
def test_every_generated_scene_is_valid(family, split):
    cid = pb.connect(pb.DIRECT)
    try:
        for doc, scene in _scenes(family, split, 50, 0):
            _independent_validity(doc, scene, cid)
    finally:
        pb.disconnect(cid)


def test_cli_generate(tmp_path, capsys):
    def run(*args: str) -> SimpleNamespace:
        code = main(["generate", *args])
        out = capsys.readouterr()
        return SimpleNamespace(returncode=code, stdout=out.out, stderr=out.err)

    out = tmp_path / "probs"
    r = run(
        "--family", "sorting", "--split", "train", "--count", "3", "--seed", "5", "--out", str(out)
    )
    assert r.returncode == 0, r.stderr
    files = sorted(p.name for p in out.iterdir())
    assert files == [
        "sorting-train-0005.json",
        "sorting-train-0006.json",
        "sorting-train-0007.json",
    ]
    assert (out / files[0]).read_text().strip() == generate_problem(
        "sorting", "train", 5
    ).model_dump_json(indent=1)
    for args, words in [
        (("--family", "towers"), "unknown family 'towers'"),
        (("--family", "distractors", "--split", "train"), "no 'train' split"),
        (("--family", "random", "--count", "-1"), "--count must be >= 0"),
        (("--family", "random", "--domain", "chess"), "unknown domain 'chess'"),
    ]:
        r = run(*args, "--out", str(tmp_path / "x"))
        assert r.returncode == 2 and words in r.stderr, r.stderr
    r = run("--family", "random", "--out", str(out / files[0]))
    assert r.returncode == 2 and "not a directory" in r.stderr
