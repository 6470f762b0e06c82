"""Problems on the small PDDLStream pick-and-place domain of tests/planner/data/pickplace/.

Blocks ``b1..bn`` start on region ``red`` at poses ``p1..pn``; regions ``red`` and
``blue`` (plus ``extra_regions``).  Samplers are trivial (the skeleton search never
calls them).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from lazytamp.planner.pddl.model import Atom, Condition, Domain, StreamFile
from lazytamp.planner.pddl.parser import load_domain, load_streams
from lazytamp.planner.samplers import from_fn, from_test
from lazytamp.planner.structs import PDDLStreamProblem

DATA = Path(__file__).resolve().parent / "data" / "pickplace"


@cache
def domain_and_streams() -> tuple[Domain, StreamFile]:
    domain = load_domain(DATA / "domain.pddl")
    return domain, load_streams(DATA / "stream.pddl", domain)


def atom(pred: str, *args: str) -> Atom:
    return Atom(pred, tuple(args))


def make_problem(
    n_blocks: int = 2,
    *,
    locked: tuple[str, ...] = ("b2",),
    weldable: tuple[str, ...] = (),
    goal: Condition | None = None,
    extra_regions: tuple[str, ...] = (),
) -> PDDLStreamProblem:
    domain, streams = domain_and_streams()
    init = {atom("handempty")}
    for r in ("red", "blue", *extra_regions):
        init.add(atom("region", r))
    for i in range(1, n_blocks + 1):
        b, p = f"b{i}", f"p{i}"
        init |= {
            atom("block", b),
            atom("pose", b, p),
            atom("atpose", b, p),
            atom("supported", b, p, "red"),
        }
    init |= {atom("locked", b) for b in locked}
    init |= {atom("weldable", b) for b in weldable}
    stream_map = {
        "sample-grasp": from_fn(lambda b: ("g",)),
        "sample-pose": from_fn(lambda b, r: ("p",)),
        "ik": from_fn(lambda b, p, g: ("q",)),
        "test-cfree": from_test(lambda q, b, p: True),
        "weld-spot": from_fn(lambda b: ("w",)),
    }
    return PDDLStreamProblem(
        domain,
        streams,
        stream_map,
        frozenset(init),
        goal if goal is not None else atom("on", "b1", "blue"),
        name=f"pickplace-{n_blocks}",
    )
