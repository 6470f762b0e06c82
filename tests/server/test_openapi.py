"""The OpenAPI document says what the server answers: one error body (``detail`` a string)
for each status a route can give, the token where the server reads it, the closed sets of
values the server accepts as enums; and the server answers as it says: every kind of body
that is no JSON alike, HEAD like GET, a 405 with every method of the path.

Against a real uvicorn server with a token on a free port (no runs are executed here)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import httpx
import pytest

from lazytamp.db.schema import RUN_STATUSES
from lazytamp.server.app import create_app
from lazytamp.server.config import ServerConfig
from lazytamp.server.errors import ErrorBody
from tests.server.conftest import live_server

pytestmark = pytest.mark.timeout(120)

TOKEN = "s3cret"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
JSON = {"content-type": "application/json", **AUTH}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    db = tmp_path_factory.mktemp("openapi") / "api.db"
    config = ServerConfig(db_path=db, workers=1, token=TOKEN, headless=True, max_body_bytes=20_000)
    with live_server(config) as url, httpx.Client(base_url=url, timeout=60) as client:
        yield client


@pytest.fixture(scope="module")
def document(server) -> dict[str, Any]:
    return server.get("/openapi.json").json()


def _operation(document: dict[str, Any], method: str, url: str) -> dict[str, Any]:
    """The operation of the document that serves ``method url``: its path, else the template
    it matches (``/problems/generate`` is a path of its own, not a ``{problem_id}``)."""
    path, paths = url.split("?")[0], document["paths"]
    if method.lower() in paths.get(path, {}):
        return dict(paths[path][method.lower()])
    for template, item in paths.items():
        if re.fullmatch(re.sub(r"\{[^}]+\}", "[^/]+", template), path) and method.lower() in item:
            return dict(item[method.lower()])
    raise AssertionError(f"{method} {url}: no operation in the document")


def _error_schema(document: dict[str, Any], operation: dict[str, Any], status: int) -> Any:
    response = operation["responses"].get(str(status))
    assert response is not None, f"status {status} not documented: {sorted(operation['responses'])}"
    ref = response["content"]["application/json"]["schema"]["$ref"]
    return document["components"]["schemas"][ref.rsplit("/", 1)[1]]


def test_a_422_body_is_as_documented_detail_a_string(server, document):
    r = server.get("/runs", params={"limit": 0})
    body = r.json()
    assert r.status_code == 422 and isinstance(body["detail"], str) and "limit" in body["detail"]
    ErrorBody.model_validate(body)  # no other field; errors as declared
    schema = _error_schema(document, _operation(document, "GET", "/runs"), 422)
    assert schema["properties"]["detail"]["type"] == "string"
    assert schema["required"] == ["detail"] and schema["additionalProperties"] is False
    assert "HTTPValidationError" not in document["components"]["schemas"]


ERRORS = [  # a request of each error status the server answers, and the status
    ("POST", "/runs", {}, {"problem": 1}, 401),  # no token
    ("DELETE", "/problems/1", {}, None, 401),
    ("GET", "/runs/424242", AUTH, None, 404),
    ("GET", "/runs/9223372036854775808", AUTH, None, 404),  # beyond 64 bits
    ("GET", "/models/424242", AUTH, None, 404),
    ("GET", "/batches/7/runs.csv", AUTH, None, 404),
    ("GET", "/view/metrics", AUTH, None, 404),
    ("GET", "/runs/1/recording", AUTH, None, 409),  # headless
    ("POST", "/problems", AUTH, {"scene": "x" * 30_000}, 413),
    ("POST", "/runs/1/cancel", AUTH, {"x": "x" * 30_000}, 413),
    ("POST", "/runs", AUTH, {"problem": "x"}, 422),
    ("GET", "/runs", AUTH, {"status": "sleeping"}, 422),
]


@pytest.mark.parametrize(("method", "url", "headers", "data", "status"), ERRORS)
def test_every_error_status_is_documented_with_its_body(
    server, document, method, url, headers, data, status
):
    if method == "GET" and data is not None:
        r = server.request(method, url, params=data, headers=headers)
    else:
        r = server.request(method, url, json=data, headers=headers)
    assert r.status_code == status, r.text
    ErrorBody.model_validate(r.json())
    operation = _operation(document, method, url)
    assert _error_schema(document, operation, status)["title"] == "ErrorBody"
    if status == 401:
        assert r.headers["www-authenticate"] == "Bearer"
        assert "WWW-Authenticate" in operation["responses"]["401"]["headers"]


def test_the_document_declares_each_routes_statuses(document):
    def statuses(method: str, path: str) -> set[str]:
        return set(document["paths"][path][method]["responses"])

    assert statuses("post", "/runs") == {"201", "401", "413", "422"}
    assert statuses("get", "/runs/{run_id}") == {"200", "404", "422"}
    assert statuses("delete", "/problems/{problem_id}") == {
        "200",
        "401",
        "404",
        "409",
        "413",
        "422",
    }
    assert statuses("get", "/runs/{run_id}/events") == {"200", "404", "422", "503"}
    assert statuses("post", "/domains/{name}/place") == {"200", "413", "422"}  # no token
    assert statuses("get", "/health") == {"200"}


def test_the_token_is_declared_where_the_server_reads_it(document):
    paths = document["paths"]
    assert paths["/runs"]["post"]["security"] == [{"HTTPBearer": []}]
    assert paths["/health"]["get"]["security"] == [{}, {"HTTPBearer": []}]  # optional
    assert "security" not in paths["/runs"]["get"]  # a read needs none, and it changes nothing
    assert "security" not in paths["/domains/{name}/place"]["post"]


def test_without_a_token_no_401_nor_security_is_documented():
    document = create_app(ServerConfig(db_path=Path("unused.db"), token=None)).openapi()
    for item in document["paths"].values():
        for operation in item.values():
            assert "401" not in operation["responses"] and "security" not in operation


BAD_BODIES = [
    (b'{"problem": ', "malformed JSON: Expecting value"),
    (b'{"problem": "\xff\xfe"}', "malformed JSON: not UTF-8 (byte 0xff at position 13)"),
    (b"[" * 9000 + b"]" * 9000, "malformed JSON: nested too deeply"),  # under the body limit
]


@pytest.mark.parametrize(("body", "detail"), BAD_BODIES, ids=["syntax", "utf8", "deep"])
def test_every_body_that_is_no_json_is_the_same_422(server, body, detail):
    r = server.post("/runs", content=body, headers=JSON)
    assert r.status_code == 422, r.text
    answer = ErrorBody.model_validate(r.json())
    assert answer.detail.startswith(detail)
    assert [e.type for e in answer.errors] == ["json_invalid"] and answer.errors[0].loc[0] == "body"


@pytest.mark.parametrize("url", ["/health", "/runs", "/runs/424242", "/batches/1/runs.csv"])
def test_head_answers_as_get_without_a_body(server, url):
    get = server.get(url, headers=AUTH)
    head = server.head(url, headers=AUTH)
    assert head.status_code == get.status_code and head.content == b""
    assert head.headers["content-type"] == get.headers["content-type"]


def test_a_405_allows_every_method_of_the_path(server):
    r = server.post("/problems/1", headers=AUTH)
    assert r.status_code == 405 and r.headers["allow"] == "DELETE, GET, HEAD, PUT"
    r = server.put("/problems/generate", json={}, headers=AUTH)  # not an id
    assert r.status_code == 405 and r.headers["allow"] == "POST"


def test_closed_query_values_are_enums_and_the_server_takes_each(server, document):
    status = next(
        p for p in document["paths"]["/runs"]["get"]["parameters"] if p["name"] == "status"
    )
    assert status["schema"]["enum"] == list(RUN_STATUSES)
    for value in status["schema"]["enum"]:
        assert server.get("/runs", params={"status": value}).status_code == 200
    r = server.get("/runs", params={"status": ""})
    assert r.status_code == 422 and r.json()["detail"].startswith("query.status:")
    tree = document["paths"]["/runs/{run_id}/tree"]["get"]["parameters"]
    assert next(p for p in tree if p["name"] == "format")["schema"]["enum"] == ["flat", "nested"]
    domains = sorted(d["name"] for d in server.get("/domains").json()["domains"])
    place = document["paths"]["/domains/{name}/place"]["post"]["parameters"][0]
    assert place["schema"]["enum"] == domains


def test_settings_bound_what_the_schema_allows(server, document):
    limit = next(p for p in document["paths"]["/runs"]["get"]["parameters"] if p["name"] == "limit")
    assert limit["schema"]["maximum"] == 1000  # max_page
    assert server.get("/runs", params={"limit": 1000}).status_code == 200
    assert server.get("/runs", params={"limit": 1001}).status_code == 422
    run = document["components"]["schemas"]["RunRequest"]["properties"]["time_limit"]
    assert run["maximum"] == 3600.0  # max_time_limit


def test_no_parameter_is_documented_as_null(document):
    text = json.dumps(
        [op.get("parameters", []) for i in document["paths"].values() for op in i.values()]
    )
    assert '"null"' not in text


@pytest.mark.parametrize(
    "body", [{"problem": True}, {"problem": "1"}, {"problem": 1, "config": {"beam_width": True}}]
)
def test_a_number_field_takes_a_json_number_only(server, body):
    r = server.post("/runs", json=body, headers=AUTH)
    assert r.status_code == 422 and "Input should be a valid" in r.json()["detail"]


def test_a_training_job_of_an_unknown_domain_is_refused_at_once(server):
    body = {"name": "m", "generate": {"domain": "nowhere", "families": ["growing"]}}
    r = server.post("/models/train", json=body, headers=AUTH)
    assert r.status_code == 422 and r.json()["detail"].startswith("generate.domain: ")


def test_a_second_app_adds_no_second_head_route():
    from lazytamp.server.routes import runs

    create_app(ServerConfig(db_path=Path("unused.db")))
    before = len(runs.router.routes)
    create_app(ServerConfig(db_path=Path("unused.db")))
    assert len(runs.router.routes) == before
    assert sum("HEAD" in r.methods for r in runs.router.routes if r.path == "/runs") == 1
