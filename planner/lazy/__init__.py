"""LAZY (paper, Algorithm 1): lazily expanded skeleton search over the optimistic problem,
streams planned just in time, computation-graph keys, the feasibility database Φ, refinement
with backtracking and the feedback priorities."""
