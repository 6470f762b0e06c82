"""Classical planning: grounding a PDDL task, bit-set states, the successor function T with
derived predicates, and the forward-search planner built on the shared search routines and
heuristics (paper, Section "Background: PDDL and PDDLStream")."""
