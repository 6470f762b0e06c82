"""CG keys (paper, Section "Computation Graph Keys") on real skeletons of the pick-place domain."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from lazytamp.planner.lazy import cg
from lazytamp.planner.lazy.cg import ComputationGraph, instance_key, is_optimistic, output_key
from lazytamp.planner.lazy.skeleton import SkeletonSpace
from tests.planner.pickplace_problem import make_problem

ROOT = Path(__file__).resolve().parents[3]


def _child(space: SkeletonSpace, node, text: str):
    for c in space.children(node):
        if str(c.action) == text or str(c.action).startswith(text):
            return c
    raise AssertionError(f"no child {text!r} among {[str(c.action) for c in space.children(node)]}")


def _grasp_key(node) -> str:
    (grasp,) = [s for s in node.action.streams if s.stream == "sample-grasp"]
    return grasp.key


def test_same_grasp_in_two_skeletons_shares_a_key():
    space = SkeletonSpace(make_problem(2), heuristic="zero")
    root = space.root()
    a = _child(space, root, "(pick b1")  # skeleton 1: pick b1
    b = _child(space, _child(space, root, "(unlock b2)"), "(pick b1")  # skeleton 2: unlock, pick b1
    assert a.action.args[2] != b.action.args[2]  # different optimistic objects ...
    assert _grasp_key(a) == _grasp_key(b) == "sample-grasp(b1)"  # ... one instance key
    assert a.cg.key_of(a.action.args[2]) == b.cg.key_of(b.action.args[2]) == "sample-grasp(b1)[0]"
    # The conf: ik of b1 at its initial pose with that grasp, in both skeletons.
    assert a.cg.key_of(a.action.args[3]) == b.cg.key_of(b.action.args[3])


def test_different_objects_or_structure_give_different_keys():
    space = SkeletonSpace(make_problem(2, locked=()), heuristic="zero")
    root = space.root()
    p1 = _child(space, root, "(pick b1")
    p2 = _child(space, root, "(pick b2")
    assert _grasp_key(p1) != _grasp_key(p2)
    assert p2.cg.key_of(p2.action.args[2]) == "sample-grasp(b2)[0]"
    # ik from the initial pose vs ik from a sampled pose: different stream structure.
    pick_conf = p1.cg.key_of(p1.action.args[3])
    place = _child(space, p1, "(place b1")
    place_conf = place.cg.key_of(place.action.args[3])
    assert pick_conf != place_conf
    assert pick_conf == "ik(b1,p1,sample-grasp(b1)[0])[0]"


def test_keys_are_stable_literal_strings():
    space = SkeletonSpace(make_problem(2), heuristic="zero")
    pick = _child(space, space.root(), "(pick b1")
    place = [c for c in space.children(pick) if c.action.args[-1] == "blue"][0]
    assert [s.key for s in place.action.streams] == [
        "sample-pose(b1,blue)",
        "ik(b1,sample-pose(b1,blue)[0],sample-grasp(b1)[0])",
        "test-cfree(ik(b1,sample-pose(b1,blue)[0],sample-grasp(b1)[0])[0],b2,p2)",
    ]
    assert place.cg.key_of(place.action.args[3]) == (
        "ik(b1,sample-pose(b1,blue)[0],sample-grasp(b1)[0])[0]"
    )
    # The node's CG holds the whole skeleton's instances in CG order.
    assert [s.stream for s in place.cg.instances] == [
        "sample-grasp",
        "ik",
        "test-cfree",
        "sample-pose",
        "ik",
        "test-cfree",
    ]


def test_computation_graph_extend_and_errors():
    cg0 = ComputationGraph()
    g = cg0.make_instance("grasp", ("b1",), ("#o0",))
    assert g.key == instance_key("grasp", ["b1"]) == "grasp(b1)"
    cg1 = cg0.extend([g])
    assert cg1.key_of("#o0") == output_key("grasp(b1)", 0) == "grasp(b1)[0]"
    assert cg0.instances == ()  # extend does not mutate
    ik = cg1.make_instance("ik", ("b1", "#o0"), ("#o1",))
    assert ik.key == "ik(b1,grasp(b1)[0])"
    assert is_optimistic("#o1") and not is_optimistic("b1")
    with pytest.raises(ValueError, match="#o9"):
        cg1.extend([cg1.make_instance("ik", ("b1", "#o9"), ("#o2",))])


# ------------------------------------------------------------- the key format lives in cg.py

_PATCHED = {
    "INSTANCE_KEY_TEMPLATE": "<{stream}|{inputs}>",
    "INPUT_KEY_SEPARATOR": ";",
    "OUTPUT_KEY_TEMPLATE": "{instance}#{index}",
}


@pytest.mark.parametrize("patched", [False, True])
def test_generated_key_expressions_equal_the_key_functions(monkeypatch, patched):
    if patched:
        for name, value in _PATCHED.items():
            monkeypatch.setattr(cg, name, value)
    for inputs in ([], ["b1"], ["b1", "p'1", "grasp(b1)[0]"]):
        srcs = [f"k{i}" for i in range(len(inputs))]
        scope = {**cg.KEY_SCOPE, **{f"k{i}": v for i, v in enumerate(inputs)}}
        src = cg.instance_key_src("sample-grasp", srcs)
        assert eval(src, scope) == cg.instance_key("sample-grasp", inputs)  # noqa: S307
        for index in (0, 3, 12):
            scope["ik"] = cg.instance_key("s", inputs)
            out = eval(cg.output_key_src("ik", index), scope)  # noqa: S307
            assert out == cg.output_key(scope["ik"], index)


@pytest.mark.parametrize("patched", [False, True])
def test_stream_of_key_reads_back_the_stream_of_an_instance_key(monkeypatch, patched):
    if patched:
        for name, value in _PATCHED.items():
            monkeypatch.setattr(cg, name, value)
    grasp = cg.instance_key("sample-grasp", ["b1"])
    nested = cg.instance_key("ik", ["b1", cg.output_key(grasp, 0), "p'1"])
    for stream, key in [
        ("sample-grasp", grasp),
        ("ik", nested),
        ("test-cfree", cg.instance_key("test-cfree", [cg.output_key(nested, 0), "b2"])),
        ("s", cg.instance_key("s", [])),
    ]:
        assert cg.stream_of_key(key) == stream, key
    # an object's key (an output, an initial object) is no instance key
    for not_instance in (cg.output_key(grasp, 0), "b1", "", cg.instance_key("", ["b1"])):
        assert cg.stream_of_key(not_instance) is None, not_instance


def test_stream_of_key_on_the_default_format():
    assert cg.stream_of_key("ik(b1,sample-pose(b1,blue)[0],sample-grasp(b1)[0])") == "ik"
    assert cg.stream_of_key("sample-grasp(b1)[0]") is None


def test_default_generated_key_expressions():
    assert cg.instance_key_src("grasp", ["kv[0]", "o1"]) == "J(('grasp(', kv[0], ',', o1, ')',))"
    assert cg.instance_key_src("grasp", []) == "J(('grasp(', ')',))"
    assert cg.output_key_src("i0", 2) == "i0 + '[2]'"


_SEARCH_WITH_PATCHED_FORMAT = """
import json, sys
from lazytamp.planner.lazy import cg
for name, value in json.loads(sys.argv[1]).items():
    setattr(cg, name, value)  # as if cg.py defined this format
from lazytamp.planner.lazy import skeleton
from tests.planner.pickplace_problem import make_problem

compiled = []
original = skeleton._Recipe._compile
def counting(self):
    compiled.append(self.name)
    original(self)
skeleton._Recipe._compile = counting

space = skeleton.SkeletonSpace(make_problem(3, locked=()), heuristic="zero")
queue, keys, mismatches = [space.root()], [], []
while queue and space.expansions < 80:
    for child in space.children(queue.pop(0)):
        queue.append(child)
        for inst in child.action.streams:
            keys.append(inst.key)
            want = cg.instance_key(inst.stream, [space.key_of(i) for i in inst.inputs])
            if inst.key != want:
                mismatches.append((inst.key, want))
            for idx, o in enumerate(inst.outputs):
                out = cg.output_key(inst.key, idx)
                if not space.key_of(o) == child.cg.key_of(o) == out:
                    mismatches.append((space.key_of(o), child.cg.key_of(o), out))
print(json.dumps({"keys": keys, "mismatches": mismatches, "compiled": len(compiled)}))
"""


def test_changing_the_format_in_cg_changes_every_key_of_a_search():
    """Every CG key of a skeleton search (the recipes' interpreted and generated code, the
    nodes' computation graphs) follows cg.py's templates: a search run with another format
    defined there has only keys of that format."""
    proc = subprocess.run(
        [sys.executable, "-c", _SEARCH_WITH_PATCHED_FORMAT, json.dumps(_PATCHED)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    assert got["compiled"] > 0  # the generated recipes ran, not only the interpreted ones
    assert got["mismatches"] == []
    assert len(got["keys"]) > 100
    assert all(k.startswith("<") and "(" not in k and "[" not in k for k in got["keys"])
    assert "<sample-grasp|b1>" in got["keys"]
    assert "<ik|b1;p1;<sample-grasp|b1>#0>" in got["keys"]
