"""What the edge refuses before a run is queued or a stream starts: configurations that
cannot run (an unknown policy, a negative seed, a time limit that is not finite: 422 naming
the field) and resumes that cannot be served (a ``Last-Event-ID`` that is no event id, a
``since`` beyond 64 bits: 422 naming it; a blank ``Last-Event-ID`` is ignored)."""

from __future__ import annotations

import pytest

from lazytamp.db import Database, queries
from lazytamp.server.routes import events, runs

from .conftest import add_problem

# ------------------------------------------------------------------ configurations that cannot run


@pytest.fixture
def runs_client(make_client):
    return make_client(runs)


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"config": {"priority": "levints", "policy": "no-such-policy"}}, "config.policy"),
        ({"configs": [{}, {"policy": "nope"}]}, "configs[1].policy"),
        ({"seeds": [0, -1]}, "seeds[1]"),
        ({"seed": -5}, "seed"),
        ({"seed": 2**63}, "seed"),
        ({"config": {"beam_width": -3}}, "config.beam_width"),
        ({"config": {"n_max": -1}}, "config.n_max"),
        ({"config": {"max_skeletons": 0}}, "config.max_skeletons"),
    ],
)
def test_configs_that_cannot_run_are_refused_naming_the_field(runs_client, db, body, field):
    pid = add_problem(db)
    r = runs_client.post("/runs", json={"problems": [pid], "time_limit": 1, **body})
    assert r.status_code == 422 and f"{field}: " in r.json()["detail"], r.json()


def test_known_policy_and_largest_seed_are_accepted(runs_client, db):
    pid = add_problem(db)
    body = {"problem": pid, "config": {"policy": "uniform"}, "seeds": [0, 2**63 - 1]}
    assert runs_client.post("/runs", json=body).status_code == 201


@pytest.mark.parametrize("limit", ["NaN", "Infinity", "-Infinity"])
def test_time_limit_must_be_finite(runs_client, db, limit):
    pid = add_problem(db)
    raw = f'{{"problems": [{pid}], "time_limit": {limit}}}'.encode()
    r = runs_client.post("/runs", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422 and "time_limit" in r.json()["detail"], r.json()


# ------------------------------------------------------------------ SSE resume


def _finished_run(db: Database) -> int:
    pid = add_problem(db)
    with db.write() as conn:
        _, (run,) = queries.create_batch(conn, [(pid, "{}", 0)], 5.0)
        queries.claim_next_run(conn)
        queries.insert_events(conn, run, 0, [{"kind": "a", "t": 1.0}, {"kind": "b", "t": 2.0}])
        queries.finish_run(conn, run, status="solved", message="solved")
    return run


@pytest.mark.parametrize(
    "header",
    ["²".encode("latin-1"), "١".encode(), b"12x", b"-1", str(2**63).encode(), b"9" * 40],
)
def test_bad_last_event_id_is_a_422_naming_the_header(make_client, db, header):
    run = _finished_run(db)
    r = make_client(events).get(f"/runs/{run}/events", headers={"Last-Event-ID": header})
    assert r.status_code == 422 and "Last-Event-ID" in r.json()["detail"], r.text


def test_since_beyond_64_bits_is_a_422_and_blank_last_event_id_is_ignored(make_client, db):
    run = _finished_run(db)
    client = make_client(events)
    r = client.get(f"/runs/{run}/events", params={"since": 2**63})
    assert r.status_code == 422 and "since" in r.json()["detail"]
    text = client.get(f"/runs/{run}/events", headers={"Last-Event-ID": " "}).text
    assert "id: 0\nevent: a" in text and text.rstrip().endswith('"status": "solved"}')
    resumed = client.get(f"/runs/{run}/events", headers={"Last-Event-ID": " 0 "}).text
    assert "event: a" not in resumed and "id: 1\nevent: b" in resumed
