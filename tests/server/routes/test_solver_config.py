"""GET /solver-config: SolverConfig's JSON schema and defaults (LazyConfig's, field by field)."""

from __future__ import annotations

import dataclasses

import pydantic
import pytest

from lazytamp.planner.configs import NAMED_CONFIGS, named_config
from lazytamp.planner.structs import LazyConfig
from lazytamp.server.models import LAZY_FIELDS, SolverConfig
from lazytamp.server.routes import solver_config


def test_schema_and_defaults_follow_lazy_config(make_client):
    body = make_client(solver_config).get("/solver-config").json()
    props = body["schema"]["properties"]
    lazy = {f.name: f.default for f in dataclasses.fields(LazyConfig)}
    assert set(props) == {*lazy, "name", "warm_start", "record_events"}
    assert body["defaults"] == {**lazy, "name": None, "warm_start": False, "record_events": True}
    assert props["search"]["enum"] == ["bfs", "beam", "policy_only"]
    assert props["n_max"]["minimum"] == 1
    assert all(p.get("description") for p in props.values())
    assert body["schema"]["additionalProperties"] is False


def test_the_model_round_trips_through_its_json():
    config = SolverConfig.model_validate({"search": "beam", "beam_width": 4, "warm_start": True})
    again = SolverConfig.model_validate_json(config.model_dump_json())
    assert again == config
    assert again.lazy_config() == LazyConfig(search="beam", beam_width=4)


def test_named_configurations_are_listed_with_their_fields(make_client):
    body = make_client(solver_config).get("/solver-config").json()
    names = NAMED_CONFIGS.names()
    name_prop = body["schema"]["properties"]["name"]
    assert [b.get("enum") for b in name_prop["anyOf"] if b.get("type") != "null"] == [names]
    assert list(body["named"]) == names
    for name, entry in body["named"].items():
        assert entry["description"] == NAMED_CONFIGS.get(name).description
        cfg = entry["config"]
        assert cfg["name"] == name
        assert {k: cfg[k] for k in LAZY_FIELDS} == dataclasses.asdict(named_config(name))
    assert body["named"]["beam1"]["config"]["policy"] == "gat"


def test_a_name_and_its_overrides():
    cfg = SolverConfig.model_validate({"name": "search-only", "n_max": 3, "warm_start": True})
    assert cfg.lazy_config() == dataclasses.replace(named_config("search-only"), n_max=3)
    assert cfg.name == "search-only" and cfg.warm_start
    # a bare name stands for {"name": ...}; null overrides too (policy: uniform by default)
    assert SolverConfig.model_validate("lazy-hadd-unit").lazy_config() == named_config(
        "lazy-hadd-unit"
    )
    assert SolverConfig.model_validate({"name": "search-only", "policy": None}).policy is None
    # stored and read back: the same configuration (the fields given win over the name's)
    again = SolverConfig.model_validate_json(cfg.model_dump_json())
    assert again == cfg


def test_unknown_name_and_policy_only_without_levints_are_refused():
    with pytest.raises(pydantic.ValidationError) as exc:
        SolverConfig.model_validate({"name": "beam2"})
    (err,) = exc.value.errors()
    assert err["loc"] == ("name",) and "'beam1'" in err["msg"] and "'search-only'" in err["msg"]
    with pytest.raises(pydantic.ValidationError) as exc:
        SolverConfig.model_validate({"search": "policy_only"})
    (err,) = exc.value.errors()
    assert err["loc"] == ("priority",) and "needs priority levints" in err["msg"]
    ok = SolverConfig.model_validate({"search": "policy_only", "priority": "levints"})
    assert ok.lazy_config().search == "policy_only"
