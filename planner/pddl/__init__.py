"""PDDL and PDDLStream front end: typed model (``model``) and parser (``parser``).

Paper, Section "Background: PDDL and PDDLStream".
"""

from lazytamp.planner.pddl.model import PDDLError
from lazytamp.planner.pddl.parser import (
    load_domain,
    load_problem,
    load_streams,
    parse_domain,
    parse_problem,
    parse_streams,
)

__all__ = [
    "PDDLError",
    "load_domain",
    "load_problem",
    "load_streams",
    "parse_domain",
    "parse_problem",
    "parse_streams",
]
