"""The policy network (lazytamp.planner.policy.model): a distribution over each state's
applicable actions, invariant to the order of the objects, the same batched and one by one."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lazytamp.planner.policy.examples import ActionChoice
from lazytamp.planner.policy.model import NetworkShape, PolicyNetwork, collate
from tests.planner.policy.synthetic import OPERATORS, actions_of, examples, permuted, scene


def _network(seed: int = 0) -> PolicyNetwork:
    torch.manual_seed(seed)
    return PolicyNetwork(OPERATORS).eval()


def _probabilities(model: PolicyNetwork, items) -> np.ndarray:  # noqa: ANN001
    with torch.no_grad():
        return model(collate(items, model.operators, model.shape.max_arity)).exp().numpy()


def test_probabilities_over_a_states_actions_sum_to_one() -> None:
    model = _network()
    for example in examples(5, seed=1):
        p = _probabilities(model, [(example.graph, example.actions)])
        assert p.shape == (len(example.actions),)
        assert (p > 0).all() and p.sum() == pytest.approx(1.0, abs=1e-6)
        assert p.std() > 0  # an untrained network is not uniform: the logits read the input


def test_permuting_the_objects_permutes_the_encoding_and_keeps_the_distribution() -> None:
    model = _network()
    graph = scene(np.random.default_rng(3), 5)
    actions = actions_of(graph)
    order = [4, 2, 0, 5, 1, 3]  # node i of the permuted graph is node order[i] of the original
    other = permuted(graph, order)
    new_of = {old: new for new, old in enumerate(order)}
    moved = tuple(ActionChoice(a.operator, tuple(new_of[i] for i in a.arguments)) for a in actions)
    # the encoding is permuted: the same rows under the same names
    for name in graph.names:
        assert (other.nodes[other.index(name)] == graph.nodes[graph.index(name)]).all()
    with torch.no_grad():
        h = model.embed_objects(collate([(graph, actions)], OPERATORS, 2))
        h_other = model.embed_objects(collate([(other, moved)], OPERATORS, 2))
    assert torch.allclose(h_other, h[order], atol=1e-5)
    p = _probabilities(model, [(graph, actions)])
    p_other = _probabilities(model, [(other, moved)])
    np.testing.assert_allclose(p_other, p, atol=1e-6)


def test_batched_and_one_by_one_scoring_agree() -> None:
    model = _network()
    items = [(e.graph, e.actions) for e in examples(12, seed=2, blocks=(1, 6))]
    together = _probabilities(model, items)
    apart = np.concatenate([_probabilities(model, [item]) for item in items])
    np.testing.assert_allclose(together, apart, atol=1e-6)
    sums = np.add.reduceat(together, np.cumsum([0] + [len(a) for _, a in items[:-1]]))
    np.testing.assert_allclose(sums, 1.0, atol=1e-5)


def test_the_operator_one_hot_and_the_arguments_change_the_scores() -> None:
    model = _network()
    graph = scene(np.random.default_rng(4), 3)
    actions = (ActionChoice("pick", (1,)), ActionChoice("place", (1,)), ActionChoice("pick", (2,)))
    p = _probabilities(model, [(graph, actions)])
    assert len(set(np.round(p, 7))) == 3


def test_bad_actions_are_refused_by_name() -> None:
    graph = scene(np.random.default_rng(5), 2)
    with pytest.raises(ValueError, match="operator 'fly' is not in the model's vocabulary"):
        collate([(graph, (ActionChoice("fly", (1,)),))], OPERATORS, 2)
    with pytest.raises(ValueError, match="3 object arguments; the model reads at most 2"):
        collate([(graph, (ActionChoice("stack", (1, 2, 0)),))], OPERATORS, 2)
    with pytest.raises(ValueError, match="not a multiple of 4 heads"):
        NetworkShape(hidden=30)
    with pytest.raises(ValueError, match="operator vocabulary is empty"):
        PolicyNetwork(())
