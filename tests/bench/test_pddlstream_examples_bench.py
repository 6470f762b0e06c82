"""bench/pddlstream_examples.py: the parse coverage of every PDDLStream file pair under a
folder (an error with its file:line:col, what planning refuses), the problems it poses on the
examples it knows, and a clean skip when the folder is absent."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench import pddlstream_examples as bench

DOMAIN = """(define (domain d)
  (:predicates (p ?x) (q ?x))
  (:action a :parameters (?x) :precondition (p ?x) :effect (q ?x)))
"""
STREAMS = "(define (stream s) (:stream t :inputs (?x) :domain (p ?x) :certified (p ?x)))\n"


def test_absent_folder_is_skipped_cleanly(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert bench.main([str(tmp_path / "nowhere"), "--json", str(out)]) == 0
    assert "skipped" in json.loads(out.read_text())
    assert capsys.readouterr().out.startswith("skipped:")


def test_coverage_names_each_pairs_error_and_what_planning_refuses(tmp_path):
    good, bad, opt = tmp_path / "good", tmp_path / "bad", tmp_path / "nested" / "opt"
    for folder in (good, bad, opt):
        folder.mkdir(parents=True)
        (folder / "domain.pddl").write_text(DOMAIN)
    (good / "stream.pddl").write_text(STREAMS)
    (good / "stream_more.pddl").write_text(STREAMS.replace("stream t", "stream u"))
    (bad / "stream.pddl").write_text(STREAMS.replace(":certified (p ?x)", ":certified (p ?y)"))
    (opt / "stream.pddl").write_text("(define (stream o)\n  (:optimizer g (:objective c)))\n")
    figures = bench.report(tmp_path, time_limit=1.0)
    rows = {r["pair"]: r for r in figures["pairs"]}
    assert (figures["parsed"], figures["total"]) == (2, 3)
    assert rows["good"]["streams"] == ["stream.pddl", "stream_more.pddl"]
    assert rows["good"]["declares"]["streams"] == 2
    assert rows["bad"]["domain_parses"] and not rows["bad"]["streams_parse"]
    assert rows["bad"]["error"] == (
        f"{bad / 'stream.pddl'}:1:73: variable ?y in :certified of stream 't' is not an input"
    )
    assert rows["nested/opt"]["refused_when_planning"] == [
        f"optimizer 'g' at {opt / 'stream.pddl'}:2:3"
    ]
    assert figures["problems"] == []  # none of these is an example the script poses problems on


EXAMPLES = Path(__file__).resolve().parents[2] / ".." / "shared" / "benchmarks" / "pddlstream"


@pytest.mark.shared
@pytest.mark.skipif(not EXAMPLES.is_dir(), reason=f"PDDLStream examples absent: {EXAMPLES}")
def test_the_shared_examples_parse_and_the_posed_problems_run(tmp_path):
    out = tmp_path / "r.json"
    assert bench.main([str(EXAMPLES), "--json", str(out), "--time-limit", "5"]) == 0
    figures = json.loads(out.read_text())
    assert figures["parsed"] == figures["total"] >= 3
    by_name = {p["problem"]: p for p in figures["problems"]}
    pick = by_name["discrete_tamp/pick"]
    assert pick["solved"] and pick["cost"] == 5 and pick["length"] == 2
    assert all("status" in p and "message" in p for p in figures["problems"])
