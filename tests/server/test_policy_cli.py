"""``lazytamp policy dataset``: a family's problems solved into demonstrations (resumable), and
a store's solved runs as demonstrations (``--from-db``)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import pytest

from lazytamp.db import queries
from lazytamp.db.connection import connect
from lazytamp.db.schema import migrate
from lazytamp.domains.registry import get_domain
from lazytamp.domains.solve import solve_document
from lazytamp.planner.policy.dataset import load_dataset, load_datasets
from lazytamp.planner.structs import LazyConfig
from lazytamp.server.cli import main

pytestmark = pytest.mark.timeout(180)

DOMAIN = "rearrangement"
FAMILY = "random"  # train seeds 2 and 3: small problems, solved in well under a second


def _index(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "index.jsonl").read_text().splitlines()]


def _dataset(out: Path, *extra: str) -> int:
    argv = ["policy", "dataset", "--domain", DOMAIN, "--family", FAMILY, "--seed", "2"]
    return main([*argv, "--time-limit", "30", "--out", str(out), "--quiet", *extra])


def test_two_problems_end_to_end_and_resumed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "data"
    assert _dataset(out, "--count", "2") == 0
    assert "solved 2/2" in capsys.readouterr().out
    index = _index(out)
    assert [e["seed"] for e in index] == [2, 3]
    assert all(e["status"] == "solved" and e["split"] == "train" for e in index)
    operators = tuple(sorted(a.name for a in _problem_actions()))
    for e in index:
        ds = load_dataset(out / e["file"])
        assert ds.operators == operators
        assert len(ds.examples) == e["examples"] == e["actions"] > 0
        assert ds.sources[0]["family"] == FAMILY and ds.sources[0]["seed"] == e["seed"]
        assert ds.sources[0]["config"]["heuristic"] == "hadd"
    merged = load_datasets([out])
    assert len(merged) == sum(e["examples"] for e in index)


def _problem_actions() -> list:
    plugin = get_domain(DOMAIN)
    doc = plugin.generate(FAMILY, "train", 1, 2)[0]
    checked = plugin.check(doc)
    return list(plugin.build(checked, seed=0).domain.actions)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--count", "1", "--family", "nosuch"], "unknown family 'nosuch'"),
        (["--count", "-1"], "--count must be >= 0"),
        (["--count", "1", "--time-limit", "0"], "--time-limit must be > 0"),
    ],
)
def test_bad_input_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    assert _dataset(tmp_path / "d", *extra) == 2
    assert message in capsys.readouterr().err


def test_missing_family_out_a_file_and_bad_store(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "d"
    assert main(["policy", "dataset", "--out", str(out)]) == 2
    assert "--family is required" in capsys.readouterr().err
    afile = tmp_path / "f"
    afile.write_text("x")
    assert main(["policy", "dataset", "--family", FAMILY, "--out", str(afile)]) == 2
    assert "is not a directory" in capsys.readouterr().err
    assert main(["policy", "dataset", "--from-db", str(afile), "--out", str(out)]) == 2
    assert "not a lazytamp store" in capsys.readouterr().err
    (out / "index.jsonl").write_text("{broken\n")
    assert _dataset(out, "--count", "1") == 2
    assert "index.jsonl:1" in capsys.readouterr().err


def _store_with_runs(path: Path) -> tuple[int, int]:
    """A store with one solved run whose events are stored, and one solved run without them."""
    plugin = get_domain(DOMAIN)
    doc = plugin.check_document(plugin.generate(FAMILY, "train", 1, 3)[0]).model_dump(mode="json")
    conn = connect(path)
    migrate(conn)
    pid = queries.insert_problem(conn, doc)
    config = LazyConfig()
    _, ids = queries.create_batch(conn, [(pid, json.dumps(asdict(config)), 3)] * 2, 30.0)
    for with_events in (True, False):
        claimed = queries.claim_next_run(conn)
        assert claimed is not None
        events: list = []
        result, solution = solve_document(
            claimed.document, config, seed=claimed.seed, time_limit=30.0, on_event=events.append
        )
        assert result.solved, result.message
        if with_events:
            queries.insert_events(conn, claimed.id, 0, [e.to_dict() for e in events])
        queries.finish_run(
            conn,
            claimed.id,
            status="solved",
            message="solved",
            result_status="solved",
            plan=solution,
        )
    conn.close()
    return ids[0], len(result.plan or [])


def test_from_db(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    store = tmp_path / "lazytamp.db"
    run_id, actions = _store_with_runs(store)
    out = tmp_path / "data"
    argv = ["policy", "dataset", "--from-db", str(store), "--out", str(out), "--quiet"]
    assert main(argv) == 0
    assert "1/2 solved runs" in capsys.readouterr().out
    index = _index(out)
    assert [e["status"] for e in index] == ["solved", "no_skeleton"]
    ds = load_dataset(out / index[0]["file"])
    assert len(ds.examples) == actions
    assert ds.sources[0]["run"] == run_id and ds.sources[0]["family"] == FAMILY
    assert main(argv) == 0  # resumed: nothing new
    assert len(_index(out)) == 2


def test_policy_is_a_group_of_registered_subcommands(capsys: pytest.CaptureFixture[str]) -> None:
    from lazytamp.server.commands.policy import SUBCOMMANDS

    assert "dataset" in SUBCOMMANDS.names()
    with pytest.raises(SystemExit) as exc:
        main(["policy", "--help"])
    assert exc.value.code == 0
    assert "dataset" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["policy"])
    assert exc.value.code == 2
