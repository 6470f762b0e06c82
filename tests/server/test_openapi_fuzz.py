"""Schemathesis against the live server's OpenAPI document: every operation, with all of
Schemathesis' checks (no 5xx, documented status codes, response bodies and content types as
documented, undeclared methods answered 405 with ``Allow``, missing or ignored
authentication refused, schema-violating input refused, schema-valid input accepted), a
bounded number of examples per operation, the token on.

The server is ``create_app``'s, served by uvicorn on a free port over a temporary SQLite file
that holds two generated problems and one finished run (so ids 1 and 2 exist).  Runs it is
sent are cheap (one worker, ``max_time_limit`` 2 s, batches of at most 4); training jobs are
replaced by one that fails at once (a job imports torch in a process of its own).
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import Any

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.config import SchemathesisConfig

from lazytamp.db import Database, queries
from lazytamp.server.app import create_app
from lazytamp.server.config import ServerConfig
from tests.server.conftest import serve_app, wait_runs

pytestmark = pytest.mark.timeout(300)

TOKEN = "fuzz-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
SETTINGS: dict[str, Any] = {
    "workers": 1,
    "token": TOKEN,
    "headless": True,
    "max_time_limit": 2.0,
    "max_batch_runs": 4,
    "max_generate": 3,
}
EXAMPLES = 4  # per operation, in Schemathesis' fuzzing phase (its coverage phase adds more)

# Input the schema allows that the server checks beyond any schema, refused with a 422 that
# names the field: a problem's scene (its domain's model and geometry), a checkpoint's bytes,
# ids that must exist, fields of which a request gives one form at most.  For these
# operations a 422 is an accepted answer to schema-valid input too.
CHECKED_BEYOND_THE_SCHEMA = [
    ("POST", "/problems"),
    ("PUT", "/problems/{problem_id}"),
    ("POST", "/problems/generate"),
    ("POST", "/domains/{name}/place"),
    ("POST", "/domains/{name}/supports"),
    ("POST", "/runs"),
    ("POST", "/models"),
    ("POST", "/models/train"),
]
ACCEPTED = ["2xx", "3xx", "401", "403", "404", "409", "429"]


def _config() -> SchemathesisConfig:
    operations = [
        {
            "include-method": method,
            "include-path": path,
            "checks": {"positive_data_acceptance": {"expected-statuses": [*ACCEPTED, "422"]}},
        }
        for method, path in CHECKED_BEYOND_THE_SCHEMA
    ]
    return SchemathesisConfig.from_dict({"operations": operations})


def _document() -> dict[str, Any]:
    """The OpenAPI document of an app with the test server's settings (it depends on them,
    not on the database file; ``test_the_server_serves_this_document`` checks it)."""
    return create_app(ServerConfig(db_path=Path("unused.db"), **SETTINGS)).openapi()


schema = schemathesis.openapi.from_dict(_document(), config=_config())
CASES: Counter[str] = Counter()


class FailingTraining:
    """Training jobs that end at once, failed (``TrainingJobs``' interface)."""

    def __init__(self, db: Database) -> None:
        self.db = db

    def start(self, model_id: int, request: Any) -> None:
        with self.db.write() as conn:
            queries.update_model(conn, model_id, status="failed", message="no training here")

    def stop(self, model_id: int, timeout: float = 5.0) -> bool:
        return False

    def running(self) -> list[int]:
        return []

    def close(self) -> None:
        pass


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    app = create_app(ServerConfig(db_path=tmp_path_factory.mktemp("fuzz") / "fuzz.db", **SETTINGS))
    started = time.monotonic()
    with serve_app(app) as url:
        app.state.training.close()
        app.state.training = FailingTraining(app.state.db)
        with httpx.Client(base_url=url, headers=AUTH, timeout=30) as c:
            generated = c.post("/problems/generate", json={"family": "growing", "count": 2})
            ids = generated.json()["ids"]
            run = c.post("/runs", json={"problem": ids[0], "time_limit": 2}).json()["runs"]
            wait_runs(c, run)
        yield url
    print(
        f"\nschemathesis: {sum(CASES.values())} cases over {len(CASES)} operations"
        f" in {time.monotonic() - started:.1f} s"
    )


def test_the_server_serves_this_document(api):
    assert httpx.get(f"{api}/openapi.json", timeout=60).json() == _document()


@schema.parametrize()
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck))
def test_the_server_answers_as_its_openapi_says(case, api):
    CASES[case.operation.label] += 1
    case.call_and_validate(base_url=api, headers=AUTH, timeout=5)  # an open event stream: cut
