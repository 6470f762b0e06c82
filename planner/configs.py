"""Named configurations of LAZY: the methods of the paper's result tables, chosen by name.

Paper, Section "Results and Discussion" (the table of LAZY(h_add) against adaptive, and the
table of the policy-guided variants and the two ablations).  Each entry of ``NAMED_CONFIGS``
is a ``NamedConfig``: a ``LazyConfig`` and a description citing the row it reproduces.  The
command line (``lazytamp solve --config NAME``), the REST solver configurations
(``{"name": NAME, ...}``) and the workbench's run launcher all read this one registry; the
fields given beside a name override the named configuration's.

* ``lazy-hadd`` (the default ``LazyConfig()``): row "LAZY(h_add)": A* with h_add and the
  feedback costs 1/φ (Section "Feedback in A* Priority"), the costs in h's relaxed operators
  too (``heuristic_costs="feedback"``, this project's default).
* ``lazy-hadd-unit``: the same with h on unit costs (``heuristic_costs="unit"``), the paper's
  rule read literally (1/φ in g only).
* ``beam1``, ``beam10``, ``bfs``: rows "LAZY(beam_1)", "LAZY(beam_10)", "LAZY(bfs)": LevinTS
  (Eq. levints, π̄ ∝ π φ) with the learned policy (``policy="gat"``, ``model="default"``:
  the packaged checkpoint) under Beam_1, Beam_10 and best-first search.
* ``policy-only``: row "policy-only": the learned policy followed greedily to one skeleton,
  refined for the rest of the time (``search="policy_only"``).
* ``search-only``: row "search-only": the lazy search with feedback and no guidance policy:
  LevinTS with the uniform π.  The paper does not say which search routine the row used; this
  entry takes best-first search, the complete one (Beam_1 with a uniform π would follow
  whichever child comes first).

A name here does not check that its policy is registered (``lazytamp.planner.policy.POLICIES``):
"gat" is registered by the learned policy's module; until it is, running those entries fails
with the policy registry's message.
"""

from __future__ import annotations

from dataclasses import dataclass

from lazytamp.planner.registry import Registry
from lazytamp.planner.structs import LazyConfig


@dataclass(frozen=True)
class NamedConfig:
    """A configuration of LAZY under a name, with the paper's row it reproduces."""

    name: str
    config: LazyConfig
    description: str
    row: str | None = None  # the paper's row it reproduces, as the tables name it


NAMED_CONFIGS: Registry[NamedConfig] = Registry("named configuration")

DEFAULT_CONFIG = "lazy-hadd"
"""The name of ``LazyConfig()``."""


def _add(name: str, description: str, config: LazyConfig, row: str) -> None:
    NAMED_CONFIGS.add(name, NamedConfig(name, config, description, row))


_add(
    "lazy-hadd",
    'Table "LAZY(h_add)": A* with h_add and feedback costs 1/φ (in g and in h\'s relaxed'
    " operators); the default configuration",
    LazyConfig(),
    "LAZY(h_add)",
)
_add(
    "lazy-hadd-unit",
    'Table "LAZY(h_add)" read literally: A* with h_add, feedback costs 1/φ in g only, h on'
    " unit costs",
    LazyConfig(heuristic_costs="unit"),
    "LAZY(h_add)",
)
_add(
    "beam1",
    'Table "LAZY(beam_1)": LevinTS with the learned GATv2 policy (default model), Beam_1',
    LazyConfig(search="beam", beam_width=1, priority="levints", policy="gat", model="default"),
    "LAZY(beam_1)",
)
_add(
    "beam10",
    'Table "LAZY(beam_10)": LevinTS with the learned GATv2 policy (default model), Beam_10',
    LazyConfig(search="beam", beam_width=10, priority="levints", policy="gat", model="default"),
    "LAZY(beam_10)",
)
_add(
    "bfs",
    'Table "LAZY(bfs)": LevinTS with the learned GATv2 policy (default model), best-first search',
    LazyConfig(search="bfs", priority="levints", policy="gat", model="default"),
    "LAZY(bfs)",
)
_add(
    "policy-only",
    'Table "policy-only" (ablation): the learned policy followed greedily (argmax π̄) to one'
    " skeleton, refined for the rest of the time",
    LazyConfig(search="policy_only", priority="levints", policy="gat", model="default"),
    "policy-only",
)
_add(
    "search-only",
    'Table "search-only" (ablation): lazy search with feedback and no policy: LevinTS with the'
    " uniform π, best-first search",
    LazyConfig(search="bfs", priority="levints", policy="uniform"),
    "search-only",
)


def named_config(name: str) -> LazyConfig:
    """The configuration registered under ``name``; ValueError listing the names otherwise."""
    return NAMED_CONFIGS.get(name).config
