"""Domain-independent heuristics on delete relaxations: h_add, h_max, h_ff and goal count
(paper, Section "Skeleton Search Routines and their Priority Functions": A* with h_add)."""
