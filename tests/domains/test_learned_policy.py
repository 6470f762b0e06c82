"""The learned policy on the domains' graph encodings: the exact encoding of a two-block tower,
a distribution over a real state's applicable actions, and LAZY(levints) guided by a small
trained checkpoint ("gat") solving a generated problem."""

from __future__ import annotations

import numpy as np
import pytest

from lazytamp.domains.registry import ProblemDocument, get_domain
from lazytamp.domains.solve import solve_document
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from lazytamp.planner.policy import get_policy
from lazytamp.planner.policy.examples import ActionChoice, PolicyExample, action_choice
from lazytamp.planner.policy.graph import EDGE_FEATURES, NODE_FEATURES
from lazytamp.planner.policy.learned import GATPolicy
from lazytamp.planner.policy.training import train
from lazytamp.planner.structs import LazyConfig

CUBE_Z = 0.325 + 0.0225  # a cube's centre on a table top
TOWER = {
    "blocks": [
        {"name": "b1", "pose": [0.55, 0.0, CUBE_Z, 0.0]},
        {"name": "b2", "pose": [0.55, 0.0, CUBE_Z + 0.045, 0.5]},  # on b1
        {"name": "x1", "kind": "blocker", "pose": [0.0, 0.55, 0.375, 0.0]},
    ]
}


def _problem(name: str, doc: ProblemDocument):  # noqa: ANN202
    plugin = get_domain(name)
    checked = plugin.check(doc)
    problem = plugin.build(checked)
    problem.encoder = plugin.encoder(checked)
    return plugin, checked, problem


def test_the_exact_encoding_of_a_two_block_tower() -> None:
    doc = ProblemDocument(
        domain="rearrangement", name="tower", scene=TOWER, goal=[["on", "b1", "b2"]]
    )
    plugin, checked, _ = _problem("rearrangement", doc)
    enc = plugin.encode(checked)
    assert enc.node_feature_names == NODE_FEATURES and enc.edge_feature_names == EDGE_FEATURES
    tables = {t.name: t for t in checked.scene.tables}
    assert enc.names == (*tables, "b1", "b2", "x1")
    rows, pos = [], {}
    for t in tables.values():
        pos[t.name] = (*t.center_xy, t.top_z)
        rows.append([*pos[t.name], t.size[0], t.size[1], t.thickness, 0, 1, 0])
    pos["b1"], pos["b2"], pos["x1"] = (
        (0.55, 0.0, CUBE_Z),
        (0.55, 0.0, CUBE_Z + 0.045),
        (0.0, 0.55, 0.375),
    )
    x1 = next(b for b in checked.scene.blocks if b.name == "x1")
    rows += [[*pos["b1"], 0.045, 0.045, 0.045, 0, 0, 1], [*pos["b2"], 0.045, 0.045, 0.045, 0, 0, 1]]
    rows += [[*pos["x1"], *x1.dims, 0, 0, 1]]
    np.testing.assert_allclose(enc.nodes, np.array(rows, dtype=np.float32), atol=1e-6)
    # (is_above, is_below, goal_above, goal_below, is_near) per directed edge; then the offset to
    # the target (b2 stands on b1: near)
    relations = {
        ("b1", "red"): (1, 0, 0, 0, 0),
        ("red", "b1"): (0, 1, 0, 0, 0),
        ("b2", "b1"): (1, 0, 0, 1, 1),
        ("b1", "b2"): (0, 1, 1, 0, 1),
        ("x1", "green"): (1, 0, 0, 0, 0),
        ("green", "x1"): (0, 1, 0, 0, 0),
    }
    edges = {
        (enc.names[i], enc.names[j]): enc.edge_features[k] for k, (i, j) in enumerate(enc.edges)
    }
    assert set(edges) == set(relations) and len(enc.edges) == len(relations)
    for (a, b), flags in relations.items():
        expected = [*flags, *np.subtract(pos[b], pos[a])]
        np.testing.assert_allclose(edges[(a, b)], expected, atol=1e-6, err_msg=f"{a}->{b}")


def _examples_of(problem, count: int) -> list[PolicyExample]:  # noqa: ANN001
    """Examples at the root and its children (the first child demonstrated): a tiny dataset."""
    space = SkeletonSpace(problem, heuristic="zero")
    out, frontier = [], [space.root()]
    while frontier and len(out) < count:
        node = frontier.pop(0)
        children = space.children(node)
        if not children:
            continue
        graph = problem.encoder(node.state)
        actions = tuple(action_choice(graph, c.action.name, c.action.args) for c in children)
        out.append(PolicyExample(graph, actions, 0))
        frontier.extend(children)
    return out


@pytest.fixture(scope="module")
def pickplace_doc() -> ProblemDocument:
    return get_domain("pickplace2d").generate("growing", "train", 2, seed=0)[1]


def test_gat_probabilities_over_a_states_applicable_actions_sum_to_one(
    tmp_path, pickplace_doc
) -> None:  # noqa: ANN001
    _, _, problem = _problem("pickplace2d", pickplace_doc)
    data = _examples_of(problem, 6)
    report = train(
        data, ("pick", "place"), epochs=1, seed=0, out_path=tmp_path / "m.pt", progress=False
    )
    policy = get_policy("gat", problem, str(report.checkpoint))
    assert isinstance(policy, GATPolicy)
    space = SkeletonSpace(problem, heuristic="zero")
    for node in [space.root(), *space.children(space.root())]:
        children = space.children(node)
        p = policy.probabilities(node, children)
        assert len(p) == len(children) and all(x > 0 for x in p)
        assert sum(p) == pytest.approx(1.0, abs=1e-9)
    assert policy.probabilities(space.root(), []) == []
    # the checkpoint is loaded once per file
    assert get_policy("gat", problem, str(report.checkpoint)).model is policy.model


def test_gat_is_refused_for_a_domain_without_encoding_or_unknown_operators(
    tmp_path, pickplace_doc
) -> None:  # noqa: ANN001
    _, _, problem = _problem("pickplace2d", pickplace_doc)
    graph = problem.encoder(problem.init)
    only_pick = [PolicyExample(graph, (ActionChoice("pick", (0,)), ActionChoice("pick", (1,))), 1)]
    report = train(
        only_pick, ("pick",), epochs=1, seed=0, out_path=tmp_path / "p.pt", progress=False
    )
    with pytest.raises(
        ValueError, match=r"p\.pt: the model knows the operators pick; .* also has place"
    ):
        get_policy("gat", problem, str(report.checkpoint))
    problem.encoder = None
    with pytest.raises(ValueError, match="policy 'gat' reads a graph encoding .* has none"):
        get_policy("gat", problem, str(report.checkpoint))
    with pytest.raises(ValueError, match="has none"):
        get_policy("gat", None, None)


def test_lazy_levints_with_the_gat_policy_solves_a_generated_problem(
    tmp_path, pickplace_doc, monkeypatch: pytest.MonkeyPatch
) -> None:  # noqa: ANN001
    _, _, problem = _problem("pickplace2d", pickplace_doc)
    report = train(
        _examples_of(problem, 8),
        ("pick", "place"),
        epochs=2,
        seed=0,
        out_path=tmp_path / "small.pt",
        progress=False,
    )
    expanded: list[int] = []
    real = GATPolicy.probabilities

    def counting(self: GATPolicy, node, children):  # noqa: ANN001, ANN202
        expanded.append(len(children))
        return real(self, node, children)

    monkeypatch.setattr(GATPolicy, "probabilities", counting)
    config = LazyConfig(priority="levints", policy="gat", model=str(report.checkpoint))
    result, solution = solve_document(
        pickplace_doc.model_dump(mode="json"), config, seed=0, time_limit=60.0
    )
    assert result.solved and solution is not None, result.status
    assert expanded and sum(expanded) > 0  # the search read the policy at its expansions
    checked = get_domain("pickplace2d").check(pickplace_doc)
    assert get_domain("pickplace2d").validate(checked, solution).valid
