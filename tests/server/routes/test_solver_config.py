"""GET /solver-config: SolverConfig's JSON schema and defaults (LazyConfig's, field by field)."""

from __future__ import annotations

import dataclasses

from lazytamp.planner.structs import LazyConfig
from lazytamp.server.models import SolverConfig
from lazytamp.server.routes import solver_config


def test_schema_and_defaults_follow_lazy_config(make_client):
    body = make_client(solver_config).get("/solver-config").json()
    props = body["schema"]["properties"]
    lazy = {f.name: f.default for f in dataclasses.fields(LazyConfig)}
    assert set(props) == {*lazy, "warm_start", "record_events"}
    assert body["defaults"] == {**lazy, "warm_start": False, "record_events": True}
    assert props["search"]["enum"] == ["bfs", "beam"] and props["n_max"]["minimum"] == 1
    assert all(p.get("description") for p in props.values())
    assert body["schema"]["additionalProperties"] is False


def test_the_model_round_trips_through_its_json():
    config = SolverConfig.model_validate({"search": "beam", "beam_width": 4, "warm_start": True})
    again = SolverConfig.model_validate_json(config.model_dump_json())
    assert again == config
    assert again.lazy_config() == LazyConfig(search="beam", beam_width=4)
