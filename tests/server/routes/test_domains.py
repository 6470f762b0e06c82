"""/domains: each installed domain described as data (families, scene schema, goal predicates,
object types, placement), and the place hook over HTTP."""

from __future__ import annotations

import pytest

from lazytamp.domains.registry import DEFAULT_DOMAIN, ProblemDocument, domain_names, get_domain
from lazytamp.server.routes import domains


@pytest.fixture
def client(make_client):
    return make_client(domains)


def _described(client) -> dict[str, dict]:
    r = client.get("/domains")
    assert r.status_code == 200
    assert r.json()["default"] == DEFAULT_DOMAIN
    return {d["name"]: d for d in r.json()["domains"]}


def test_every_installed_domain_is_described(client):
    described = _described(client)
    assert sorted(described) == domain_names()
    for name, d in described.items():
        plugin = get_domain(name)
        assert d["families"] == list(plugin.families)
        assert d["splits"] == ["train", "test"]
        assert d["scene_schema"]["type"] == "object", name
        assert d["goal_predicates"], f"{name} names no goal predicate"
        for pred in d["goal_predicates"]:
            for param in pred["parameters"]:
                assert set(param["types"]) <= set(d["object_types"]), (name, param)


def test_the_rearrangement_description_drives_an_editor(client):
    d = _described(client)["rearrangement"]
    props = d["scene_schema"]["properties"]
    assert {"tables", "blocks", "arm"} <= set(props)
    block = d["scene_schema"]["$defs"]["Block"]["properties"]
    assert [i["title"] for i in block["pose"]["prefixItems"]] == ["x", "y", "z", "yaw"]
    assert block["kind"]["enum"] == ["block", "blocker"]
    assert d["object_types"] == {
        "block": [{"array": "blocks", "key": "name"}],
        "table": [{"array": "tables", "key": "name"}],
    }
    assert d["goal_predicates"] == [
        {
            "name": "on",
            "parameters": [
                {"name": "block", "types": ["block"]},
                {"name": "support", "types": ["block", "table"]},
            ],
            "text": "{0} on {1}",
        }
    ]
    assert d["placement"] == {"array": "blocks", "supports": ["table", "block"], "field": "table"}
    assert [t["name"] for t in d["new_scene"]["tables"]] == ["red", "blue", "green", "purple"]
    assert d["new_scene"]["blocks"] == []


def _scene_with(*blocks: str) -> dict:
    scene = get_domain("rearrangement").new_scene()
    scene["blocks"] = [{"name": b, "pose": [0, 0, 0, 0]} for b in blocks]
    return scene


def test_place_puts_blocks_on_tables_and_blocks(client):
    scene = _scene_with("b1", "b2")
    for name, support in (("b1", "green"), ("b2", "b1")):
        r = client.post(
            "/domains/rearrangement/place",
            json={"scene": scene, "object": name, "support": support},
        )
        assert r.status_code == 200, r.text
        scene = r.json()["scene"]
    doc = ProblemDocument(domain="rearrangement", scene=scene, goal=[["on", "b1", "red"]])
    get_domain("rearrangement").check(doc)  # every block rests: the geometry check passes
    b1, b2 = scene["blocks"]
    assert b2["pose"][:2] == b1["pose"][:2] and b2["pose"][2] > b1["pose"][2]
    r = client.post("/domains/rearrangement/supports", json={"scene": scene})
    assert r.json() == {"supports": {"b1": "green", "b2": "b1"}}
    scene["blocks"][1]["pose"][0] = 5.0  # b2 off every table and block
    r = client.post("/domains/rearrangement/supports", json={"scene": scene})
    assert r.json() == {"supports": {"b1": "green", "b2": None}}
    r = client.post("/domains/rearrangement/supports", json={"scene": {"blocks": 3}})
    assert r.status_code == 200 and r.json() == {"supports": {}}
    r = client.post("/domains/pickplace2d/supports", json={"scene": {}})
    assert r.json() == {"supports": {}}


def test_place_names_the_field_it_refuses(client):
    scene = _scene_with("b1")
    r = client.post(
        "/domains/rearrangement/place", json={"scene": scene, "object": "b1", "support": "b1"}
    )
    assert r.status_code == 422
    assert r.json()["detail"].startswith("scene.blocks[0].table: ")
    bad = {**scene, "blocks": [{"name": "b1", "pose": [0, 0]}]}
    r = client.post(
        "/domains/rearrangement/place", json={"scene": bad, "object": "b1", "support": "red"}
    )
    assert r.status_code == 422 and r.json()["detail"].startswith("scene.blocks[0].pose: ")
    r = client.post("/domains/pickplace2d/place", json={"scene": {}, "object": "b", "support": "r"})
    assert r.status_code == 422 and "has no placement" in r.json()["detail"]
    r = client.post("/domains/nowhere/place", json={"scene": {}, "object": "b", "support": "r"})
    assert r.status_code == 422 and r.json()["detail"].startswith("domain: unknown domain")


def test_place_and_supports_store_nothing_and_need_no_token(make_client, db):
    client = make_client(domains, token="s3cret")
    body = {"scene": _scene_with("b1"), "object": "b1", "support": "red"}
    assert client.post("/domains/rearrangement/place", json=body).status_code == 200
    r = client.post("/domains/rearrangement/supports", json={"scene": body["scene"]})
    assert r.status_code == 200
    assert db.read().execute("SELECT count(*) FROM problems").fetchone()[0] == 0
