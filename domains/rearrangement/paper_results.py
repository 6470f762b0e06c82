"""The paper's solve rates on the rearrangement families, for ``lazytamp evaluate``'s report.

Paper, Section "Results and Discussion": the table of LAZY(h_add) against adaptive
(``tab:hadd``) and the table of the policy-guided variants, INFORMED and the two ablations
(``tab:learning_solved``): percent of the 100 held-out test problems per family solved
within the 90 s timeout, mean and standard deviation across 5 random seeds.  The rows are
named as the tables name them (``planner.configs.NamedConfig.row``).
"""

from __future__ import annotations

from types import MappingProxyType

from lazytamp.domains.registry import ReferenceTable

FAMILY_ORDER = ("random", "clutter", "stacking", "sorting", "distractors")

# row -> (mean, std) per family, in FAMILY_ORDER, as printed in the paper
_ROWS: dict[str, tuple[tuple[float, float], ...]] = {
    "adaptive": ((72.0, 1.0), (55.4, 1.52), (61.4, 0.89), (77.2, 4.15), (86.2, 1.10)),
    "LAZY(h_add)": ((91.8, 1.10), (61.0, 1.41), (88.0, 2.35), (68.0, 1.87), (99.8, 0.45)),
    "informed": ((89.8, 0.84), (64.0, 1.00), (73.0, 1.00), (59.0, 1.82), (99.8, 0.45)),
    "LAZY(beam_1)": ((99.0, 0.0), (90.8, 1.10), (91.6, 1.82), (97.2, 0.84), (100.0, 0.0)),
    "LAZY(beam_10)": ((97.8, 0.45), (82.0, 1.41), (93.6, 0.55), (78.4, 3.36), (96.6, 1.14)),
    "LAZY(bfs)": ((98.0, 0.0), (79.2, 1.64), (93.6, 0.55), (68.8, 1.30), (100.0, 0.0)),
    "policy-only": ((83.8, 1.92), (43.4, 0.55), (76.2, 2.39), (51.4, 0.89), (98.6, 2.19)),
    # the paper prints 0.084 for clutter (most likely 0.84; kept as printed)
    "search-only": ((29.0, 0.0), (24.2, 0.084), (45.0, 0.0), (12.0, 0.0), (32.4, 0.55)),
}

PAPER = ReferenceTable(
    source='paper (LAZY, ICRA 2023), Section "Results and Discussion": table "LAZY(h_add) vs'
    ' adaptive" and the table of the learned-policy variants and ablations',
    rows=MappingProxyType(
        {
            row: MappingProxyType(dict(zip(FAMILY_ORDER, cells, strict=True)))
            for row, cells in _ROWS.items()
        }
    ),
    time_limit=90.0,
    seeds=5,
    problems_per_family=100,
)
