"""The paper's solve rates the rearrangement domain carries match the paper's tables."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from lazytamp.domains.rearrangement.paper_results import FAMILY_ORDER, PAPER
from lazytamp.domains.registry import get_domain
from lazytamp.planner.configs import NAMED_CONFIGS

ROOT = Path(__file__).resolve().parents[3]
TEX = next(
    (
        p / "shared" / "paper" / "lazy-icra2023.tex"
        for p in ROOT.parents
        if (p / "shared" / "paper" / "lazy-icra2023.tex").is_file()
    ),
    None,
)
CELL = re.compile(r"(\d+(?:\.\d+)?)\}?\s*\$\\pm\$\s*(\d+(?:\.\d+)?)")
TEX_ROWS = {  # how the tables label each row
    "adaptive": None,  # a column of the first table
    "LAZY(h_add)": None,
    "informed": r"\text{informed}",
    "LAZY(beam_1)": r"\text{$\lifted(\text{beam}_1)$}",
    "LAZY(beam_10)": r"\text{$\lifted(\text{beam}_{10})$}",
    "LAZY(bfs)": r"\text{$\lifted(\text{bfs})$}",
    "policy-only": r"\text{policy-only}",
    "search-only": r"\text{search-only}",
}


def test_the_plugin_carries_the_table_and_each_named_configuration_names_a_row():
    plugin = get_domain("rearrangement")
    assert plugin.reference is PAPER and set(plugin.families) == set(FAMILY_ORDER)
    for name in NAMED_CONFIGS:
        row = NAMED_CONFIGS.get(name).row
        assert row in PAPER.rows, f"{name}: row {row!r} is not in the paper's table"
    assert PAPER.rows["LAZY(h_add)"]["random"] == (91.8, 1.1)


@pytest.mark.skipif(TEX is None, reason="the paper's LaTeX source is not beside the repository")
def test_the_numbers_are_the_papers():
    assert TEX is not None
    text = TEX.read_text(encoding="utf-8")
    lines = text.splitlines()
    first = {}  # the first table: one line per family, adaptive then LAZY(h_add)
    for family in FAMILY_ORDER:
        line = next(ln for ln in lines if ln.strip().lower().startswith(family + " "))
        first[family] = [tuple(map(float, m)) for m in CELL.findall(line)]
    for i, row in enumerate(("adaptive", "LAZY(h_add)")):
        assert dict(PAPER.rows[row]) == {f: first[f][i] for f in FAMILY_ORDER}
    for row, label in TEX_ROWS.items():
        if label is None:
            continue
        line = next(
            ln
            for ln in lines
            if ln.strip().startswith(label + "\t") or ln.strip().startswith(label + " ")
        )
        cells = [tuple(map(float, m)) for m in CELL.findall(line)]
        assert len(cells) == 5, line
        assert dict(PAPER.rows[row]) == dict(zip(FAMILY_ORDER, cells, strict=True)), row
