"""Register a hand-built policy under a name for one test: the policy registry
(``lazytamp.planner.policy.POLICIES``, and the server's reference to it when loaded) is
replaced by a copy holding the uniform policy and the given factories, restored by
``monkeypatch`` afterwards."""

from __future__ import annotations

import sys

import pytest

from lazytamp.planner import policy as policy_module
from lazytamp.planner.policy import PolicyFactory, uniform_policy
from lazytamp.planner.registry import Registry


def register_policies(monkeypatch: pytest.MonkeyPatch, **factories: PolicyFactory) -> Registry:
    registry: Registry[PolicyFactory] = Registry("policy")
    registry.add("uniform", uniform_policy)
    for name, factory in factories.items():
        registry.add(name, factory)
    monkeypatch.setattr(policy_module, "POLICIES", registry)
    models = sys.modules.get("lazytamp.server.models")
    if models is not None:
        monkeypatch.setattr(models, "POLICIES", registry)
    return registry


class FixedPolicy:
    """π(a|s) by the child's action name: ``weights[name]`` (1 for names not given),
    normalised over the children."""

    def __init__(self, weights: dict[str, float]) -> None:
        self.weights = weights

    def probabilities(self, node, children):
        w = [self.weights.get(c.action.name, 1.0) for c in children]
        z = sum(w)
        return [x / z for x in w] if z else [0.0] * len(w)
