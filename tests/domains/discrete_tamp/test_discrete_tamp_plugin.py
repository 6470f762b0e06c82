"""The discrete_tamp plugin: documents refused naming the field, its own PDDL (with the
``Unsafe`` axiom over a negated test and a ``:rule``) and the example's unmodified files solve
its problems with valid replays, the replay names the first violation, the drawing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lazytamp.domains.discrete_tamp.scene import FAMILIES, problem, world_of
from lazytamp.domains.discrete_tamp.world import GridWorld, replay
from lazytamp.domains.registry import ProblemDocument, UnsupportedHook, get_domain
from lazytamp.planner.lazy.algorithm import lazy
from lazytamp.planner.structs import LazyConfig

ROOT = Path(__file__).resolve().parents[3]
HERE = ROOT / "domains" / "discrete_tamp"
EXAMPLES = (ROOT / ".." / "shared" / "benchmarks" / "pddlstream" / "discrete_tamp").resolve()
PLUGIN = get_domain("discrete_tamp")


def _solve(doc: ProblemDocument, folder: Path | None = None) -> dict:
    checked = PLUGIN.check(doc)
    built = PLUGIN.build(checked) if folder is None else PLUGIN.build_from(checked, folder)
    assert built.known_values and built.name == doc.name
    assert any(s.rule for s in built.streams.streams)  # the :rule is read
    result = lazy(built, LazyConfig(), time_limit=20.0, seed=0)
    assert result.status == "solved", (doc.name, result.message)
    solution = json.loads(json.dumps(PLUGIN.solution_to_json(checked, result)))
    assert solution["violations"] == []
    assert PLUGIN.validate(checked, solution).valid
    return solution


@pytest.mark.parametrize("name", FAMILIES)
def test_its_problems_solve_on_its_own_pddl_and_replay(name):
    plan = _solve(problem(name))["plan"]
    if name == "place-beside":  # b0 set down at cell 3 while b1 stands at cell 1
        assert plan[-1]["action"] == "place"
        assert list(plan[-1]["values"].values()) == ["b0", [3, 0], [3, 1]]


@pytest.mark.shared
@pytest.mark.skipif(not EXAMPLES.is_dir(), reason=f"PDDLStream's examples absent: {EXAMPLES}")
@pytest.mark.parametrize("name", FAMILIES)
def test_its_problems_solve_on_the_unmodified_example_files(name):
    _solve(problem(name), folder=EXAMPLES)
    for own in ("domain.pddl", "stream.pddl"):
        assert (HERE / own).read_text() != (EXAMPLES / own).read_text()


def test_generated_variations_solve_and_are_reproducible():
    docs = PLUGIN.generate("place-beside", "test", 3, seed=2)
    assert docs == PLUGIN.generate("place-beside", "test", 3, seed=2)
    assert all(d.scene["cells"][0]["x"] in (2, 3, 4, 5) for d in docs)
    for doc in docs + PLUGIN.generate("pick", "train", 2, seed=0):
        _solve(doc)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"scene": {"blocks": []}}, r"scene\.blocks: List should have at least 1"),
        ({"scene": {"blocks": [{"name": "b0", "x": -1}]}}, r"scene\.blocks\.0\.x"),
        (
            {"scene": {"blocks": [{"name": "b0", "x": 0}, {"name": "b1", "x": 0}]}},
            r"scene\.blocks\.1\.x: b1 shares cell 0 with b0",
        ),
        ({"goal": [["atpose", "b0", "c9"]]}, r"goal\.0: expected \['atpose'"),
        ({"goal": [["holding", "b7"]]}, r"goal\.0: .* does not name a block"),
        ({"goal": [["on", "b0", "c3"]]}, r"goal\.0: unknown goal predicate 'on'"),
        ({"init": [["holding", "b0"]]}, r"init\.0: discrete_tamp takes no extra"),
    ],
)
def test_bad_documents_are_refused_naming_the_field(change, message):
    data = {**problem("move-one").model_dump(mode="json"), **change}
    with pytest.raises(ValueError, match=message):
        PLUGIN.check(ProblemDocument.model_validate(data))


def test_the_replay_names_the_first_violation():
    plan = [
        ("move", ((0, 5), (0, 1))),
        ("pick", ("b0", (0, 0), (0, 1))),
        ("move", ((0, 1), (1, 1))),
        ("place", ("b0", (1, 0), (1, 1))),
    ]
    blocks = {"b0": 0, "b1": 1}
    assert replay(GridWorld(blocks, ("AtPose", "b0", (1, 0))), plan) == (
        "step 3: place: b0 at (1, 0) collides with b1"
    )
    assert replay(GridWorld(blocks, ("Holding", "b0")), plan[:2]) is None
    assert replay(GridWorld(blocks, ("Holding", "b0")), plan[:1]).startswith("goal: ")
    assert replay(GridWorld(blocks, ("Holding", "b0")), [plan[0], plan[0]]).startswith(
        "step 1: move: the robot cannot move"
    )
    world = world_of(PLUGIN.check(problem("move-one")))
    assert world == GridWorld({"b0": 0}, ("AtPose", "b0", (3, 0)), (3,))


def test_the_drawing_and_the_hooks_it_lacks():
    checked = PLUGIN.check(problem("place-beside"))
    drawing = PLUGIN.draw(checked)
    assert {b.name: b.kind for b in drawing.bodies} == {
        "c3": "region",
        "b0": "block",
        "b1": "block",
        "robot": "robot",
    }
    assert [(g.body, g.target) for g in drawing.goals] == [("b0", "c3")]
    with pytest.raises(UnsupportedHook, match="'discrete_tamp' has no graph encoding"):
        PLUGIN.encode(checked)


def test_the_example_document_solves_through_the_cli(tmp_path, capsys):
    from lazytamp.server.cli import main

    example = ROOT / "examples" / "discrete_tamp_place_beside.json"
    out = tmp_path / "solution.json"
    assert main(["solve", str(example), "--time-limit", "20", "--json", str(out)]) == 0
    assert "status=solved" in capsys.readouterr().out
    assert main(["validate", str(example), str(out)]) == 0
    assert ProblemDocument.model_validate_json(example.read_text()) == problem("place-beside")
