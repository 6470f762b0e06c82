"""The skeleton-search policy π(a|s, G) (paper, Section "Skeleton Search Routines and their
Priority Functions", Eq. levin, and Section "Architecture and Training of the Skeleton Search
Policy").

A policy maps a search node (its logical state and partial skeleton, the goal being the
problem's) and the node's children (one per applicable ground action) to a probability
distribution over those children.  LevinTS (``lazytamp.planner.lazy.priority``) multiplies
these by φ and renormalises (Section "Feedback in LevinTS Priority").  ``UniformPolicy`` is the
uninformed policy; ``MixedPolicy`` mixes a policy with it, (1 - ε) π + ε / |children|, so that
no action's probability falls below ε / |children| (LevinTS's bound on the search effort,
d0 / π(n), then holds for any policy, and feedback's factor φ moves π̄ off an action the policy
is sure of after about |children| / ε failures instead of 1 / π of its alternatives).
``POLICIES`` is the registry of policies chosen by name: each entry is a factory that takes
the problem being solved (a learned policy encodes its states with the problem's ``encoder``)
and the model to load (``LazyConfig.model``: a checkpoint's name or path; None for a policy
without one) and returns the policy; a learned policy is registered there beside the uniform
one: "gat" (``lazytamp.planner.policy.learned``), by import path so that torch is loaded only
when it is chosen.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from lazytamp.planner.registry import Registry

if TYPE_CHECKING:
    from lazytamp.planner.structs import PDDLStreamProblem


@runtime_checkable
class Policy(Protocol):
    def probabilities(self, node: Any, children: Sequence[Any]) -> Sequence[float]:
        """π(a|s, G) for each child of ``node`` (same order); non-negative, summing to 1."""
        ...


class UniformPolicy:
    """π(a|s, G) = 1 / |children|."""

    name = "uniform"

    def probabilities(self, node: Any, children: Sequence[Any]) -> list[float]:
        n = len(children)
        return [1.0 / n] * n if n else []


def check_mix(epsilon: float) -> None:
    """ValueError unless the mix ε (``LazyConfig.policy_mix``) is in [0, 1]."""
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"policy_mix ε must be in [0, 1], got {epsilon}")


class MixedPolicy:
    """π_ε(a|s, G) = (1 - ε) π(a|s, G) + ε / |children|: ``policy`` mixed with the uniform one."""

    def __init__(self, policy: Policy, epsilon: float) -> None:
        check_mix(epsilon)
        self.policy = policy
        self.epsilon = epsilon

    def probabilities(self, node: Any, children: Sequence[Any]) -> list[float]:
        n = len(children)
        if not n:
            return []
        e = self.epsilon
        floor = e / n
        return [(1.0 - e) * p + floor for p in self.policy.probabilities(node, children)]


PolicyFactory = Callable[["PDDLStreamProblem | None", "str | None"], Policy]
"""Builds the policy for one problem (None: no problem at hand) from a model (None: none)."""

POLICIES: Registry[PolicyFactory] = Registry("policy")


@POLICIES.register("uniform")
def uniform_policy(problem: PDDLStreamProblem | None = None, model: str | None = None) -> Policy:
    """The uniform policy (it reads nothing of the problem and has no model)."""
    return UniformPolicy()


# the learned policy (lazytamp.planner.policy.learned), imported, with torch, when first chosen
POLICIES.add_path("gat", "lazytamp.planner.policy.learned:gat_policy")


def _factory(name: str | None) -> PolicyFactory:
    """The factory registered under ``name`` (``None``: uniform), its module imported; ValueError
    listing the registered names for an unknown one."""
    return POLICIES.get("uniform" if name is None else name)


def import_policy(name: str | None) -> None:
    """Import the code of the policy registered under ``name`` (torch and PyTorch Geometric for
    "gat", several seconds in a fresh process) without building it: a caller does this before a
    run's time limit starts, so that the limit is spent on planning, not on loading libraries.
    ValueError listing the registered names for an unknown one."""
    _factory(name)


def get_policy(
    name: str | None,
    problem: PDDLStreamProblem | None = None,
    model: str | None = None,
    mix: float = 0.0,
) -> Policy:
    """The policy registered under ``name`` for ``problem`` with ``model`` (``None`` means
    uniform), mixed with the uniform policy by ``mix`` (ε of ``MixedPolicy``; 0: as it is);
    ValueError listing the registered names for an unknown one."""
    check_mix(mix)  # before a model is loaded
    policy = _factory(name)(problem, model)
    return MixedPolicy(policy, mix) if mix > 0.0 and name not in (None, "uniform") else policy
