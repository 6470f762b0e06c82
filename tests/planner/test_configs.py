"""Named configurations: one per method of the paper's result tables."""

from __future__ import annotations

import dataclasses

import pytest

from lazytamp.planner.configs import DEFAULT_CONFIG, NAMED_CONFIGS, NamedConfig, named_config
from lazytamp.planner.registry import Registry
from lazytamp.planner.structs import LazyConfig


def test_the_paper_rows_are_named():
    assert isinstance(NAMED_CONFIGS, Registry)
    assert NAMED_CONFIGS.names() == [
        "lazy-hadd",
        "lazy-hadd-unit",
        "beam1",
        "beam10",
        "bfs",
        "policy-only",
        "search-only",
    ]
    for name in NAMED_CONFIGS:
        entry = NAMED_CONFIGS.get(name)
        assert isinstance(entry, NamedConfig) and entry.name == name
        assert entry.description.startswith('Table "'), name
        assert isinstance(entry.config, LazyConfig)


def test_each_row_has_its_options():
    assert named_config(DEFAULT_CONFIG) == LazyConfig() == named_config("lazy-hadd")
    assert named_config("lazy-hadd-unit") == LazyConfig(heuristic_costs="unit")
    learned = {"priority": "levints", "policy": "gat", "model": "default"}
    for name, search, width in (("beam1", "beam", 1), ("beam10", "beam", 10), ("bfs", "bfs", 1)):
        cfg = named_config(name)
        assert (cfg.search, cfg.beam_width) == (search, width), name
        assert {k: getattr(cfg, k) for k in learned} == learned, name
        assert cfg.feedback
    po = named_config("policy-only")
    assert po.search == "policy_only" and po.policy == "gat" and po.priority == "levints"
    so = named_config("search-only")
    assert so.policy == "uniform" and so.priority == "levints" and so.feedback
    # each name is a distinct configuration
    configs = [dataclasses.astuple(named_config(n)) for n in NAMED_CONFIGS]
    assert len(set(configs)) == len(configs)


def test_unknown_name_lists_the_choices():
    with pytest.raises(ValueError, match="unknown named configuration 'beam2'; choose one of"):
        named_config("beam2")
