"""Computation graphs (CG) and CG keys.

Paper, Section "Lazy Stream Instantiation in Skeleton Search" (the CG: a directed
acyclic hypergraph whose roots are objects of I, whose hyper-edges are stream
instances and whose inner and leaf nodes are sampled objects) and Section
"Computation Graph Keys" (two objects share a key iff, barring a renaming of
variables, they have identical computation graphs).

A CG key is built structurally, which *is* the canonical renaming: an initial
object's key is its name; a sampled object's key is
``stream(key(input_1),...,key(input_k))[i]`` for the i-th output of the stream
instance that produced it.  So "a grasp of b1" is ``grasp(b1)[0]`` in every
skeleton, whatever the optimistic object is called there, and the key is the same
in every run.  A stream instance's key is ``stream(key(inputs)...)``; Φ counts
attempts and successes per stream-instance key.  A negated test (PDDLStream's negated stream,
``lazytamp.planner.lazy.negated``) is the stream ``~<test>``: its key ``~test-cfree(p1,p2)`` is
distinct from the test's, and Φ counts under it how often the negation held; a disjunction of tests
(``lazytamp.planner.lazy.negated``) is the stream ``<test>|<test>``, its key as distinct.

This module is the only definition of the key format (``INSTANCE_KEY_TEMPLATE``,
``INPUT_KEY_SEPARATOR``, ``OUTPUT_KEY_TEMPLATE``): keys are built by ``instance_key`` and
``output_key`` and read back by ``stream_of_key`` (a key's stream, for the server's Φ
table), and generated code (the skeleton search's compiled child recipes) inlines
the expressions ``instance_key_src`` / ``output_key_src`` derive from the same templates,
so a change here changes every key.  ``StreamInstance``, ``ComputationGraph`` and the key
functions are shared by skeleton search, refinement, Φ and the server.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from string import Formatter

from lazytamp.planner.codegen import tuple_src

OPTIMISTIC_PREFIX = "#"
# the name of a negated test (PDDLStream's negated stream): ``~test-cfree`` holds where
# ``test-cfree`` fails; its instances' keys (``~test-cfree(p1,p2)``) are distinct from the test's
NEGATED_PREFIX = "~"


def negated_stream(name: str) -> str:
    """The name of the negated test of stream ``name`` (also of its certified predicates)."""
    return NEGATED_PREFIX + name


def negated_base(name: str) -> str | None:
    """The test a negated test's name negates; None for any other stream."""
    return name[len(NEGATED_PREFIX) :] if name.startswith(NEGATED_PREFIX) else None


# the name of a disjunction of tests (``test-cfree|test-cfreeb``, from a negated derived predicate
# whose body negates several certified atoms): it holds where one of the tests succeeds; its
# instances' keys (``test-cfree|test-cfreeb(p,p2,p,g)``) are distinct from each test's
DISJUNCTION_SEPARATOR = "|"


def disjunctive_stream(names: Sequence[str]) -> str:
    """The name of the disjunction of the tests ``names`` (also of their certified predicates)."""
    return DISJUNCTION_SEPARATOR.join(names)


def disjunct_streams(name: str) -> tuple[str, ...] | None:
    """The tests a disjunction's name joins; None for any other stream."""
    return tuple(name.split(DISJUNCTION_SEPARATOR)) if DISJUNCTION_SEPARATOR in name else None


def is_optimistic(obj: str) -> bool:
    """Optimistic (not yet sampled) objects are named ``#o<k>``; initial objects never start with '#'."""
    return obj.startswith(OPTIMISTIC_PREFIX)


@dataclass(frozen=True, slots=True)  # slots: a search tree holds about one per stream per node
class StreamInstance:
    """One hyper-edge of a CG: a stream applied to input objects, producing optimistic output objects."""

    stream: str
    inputs: tuple[str, ...]  # initial object names or optimistic objects ("#o3")
    outputs: tuple[str, ...]  # optimistic objects it produces (empty for a test)
    key: str  # CG key of this instance: stream(key(input)...)

    def __str__(self) -> str:
        outs = f" -> {', '.join(self.outputs)}" if self.outputs else ""
        return f"{self.stream}({', '.join(self.inputs)}){outs}"


# The CG key format, defined here only: every key of the planner is built by the two functions
# below or by the expressions ``instance_key_src`` / ``output_key_src`` generate from these
# templates (``str.format`` fields; no conversions or format specs).
INSTANCE_KEY_TEMPLATE = "{stream}({inputs})"  # a stream instance: its stream, its input keys
INPUT_KEY_SEPARATOR = ","  # between the input keys of ``{inputs}``
OUTPUT_KEY_TEMPLATE = "{instance}[{index}]"  # the index-th output of an instance


def instance_key(stream: str, input_keys: Iterable[str]) -> str:
    """CG key of a stream instance: ``stream(key(input_1),...,key(input_k))``."""
    return INSTANCE_KEY_TEMPLATE.format(stream=stream, inputs=INPUT_KEY_SEPARATOR.join(input_keys))


def output_key(instance_key_: str, index: int) -> str:
    """CG key of the ``index``-th output object of the instance whose key is ``instance_key_``."""
    return OUTPUT_KEY_TEMPLATE.format(instance=instance_key_, index=index)


def stream_of_key(key: str) -> str | None:
    """The stream name of a stream instance's CG key, read with ``INSTANCE_KEY_TEMPLATE``:
    ``stream_of_key(instance_key("grasp", ["b1"])) == "grasp"``.  None for a string that is not
    an instance key (an object's key such as ``b1`` or ``grasp(b1)[0]``, or an empty stream)."""
    prefix, middle, suffix = _instance_key_literals()
    if not (key.startswith(prefix) and key.endswith(suffix)):
        return None
    body = key[len(prefix) : len(key) - len(suffix)]
    stream, found, _ = body.partition(middle)
    return stream if found and stream else None


def _instance_key_literals() -> tuple[str, str, str]:
    """The literal text of ``INSTANCE_KEY_TEMPLATE`` before ``{stream}``, between ``{stream}``
    and ``{inputs}``, and after ``{inputs}`` (the middle one must not be empty, or a key could
    not be read back)."""
    parts = list(_fields(INSTANCE_KEY_TEMPLATE))
    names = [name for _, name in parts if name is not None]
    if names != ["stream", "inputs"] or not parts[1][0]:
        raise ValueError(
            f"INSTANCE_KEY_TEMPLATE {INSTANCE_KEY_TEMPLATE!r}: expected text, {{stream}}, "
            "a separating text, {inputs}, text"
        )
    suffix = parts[2][0] if len(parts) > 2 else ""
    return parts[0][0], parts[1][0], suffix


# Names the expressions of ``instance_key_src`` / ``output_key_src`` use: generated code
# that computes keys runs in a scope holding them.
KEY_SCOPE: Mapping[str, object] = {"J": "".join}


def instance_key_src(stream: str, input_key_srcs: Sequence[str]) -> str:
    """A Python expression (over ``KEY_SCOPE``) equal to ``instance_key(stream, inputs)`` where
    ``inputs`` are the values of the expressions ``input_key_srcs``, inlined from
    ``INSTANCE_KEY_TEMPLATE``: the literal text (with the stream name) and the input keys are
    joined in one call, e.g. ``J(('grasp(', k0, ',', k1, ')',))``."""
    pieces: list[str] = []
    literal = ""
    for text, name in _fields(INSTANCE_KEY_TEMPLATE):
        literal += text
        if name == "stream":
            literal += stream
        elif name == "inputs":
            if literal:
                pieces.append(repr(literal))
            literal = ""
            for i, src in enumerate(input_key_srcs):
                if i:
                    pieces.append(repr(INPUT_KEY_SEPARATOR))
                pieces.append(src)
        elif name is not None:
            raise ValueError(f"INSTANCE_KEY_TEMPLATE: unknown field {name!r}")
    if literal:
        pieces.append(repr(literal))
    return f"J({tuple_src(pieces)})"


def output_key_src(instance_key_src_: str, index: int) -> str:
    """A Python expression equal to ``output_key(k, index)`` where ``k`` is the value of the
    expression ``instance_key_src_``, inlined from ``OUTPUT_KEY_TEMPLATE`` as a concatenation,
    e.g. ``k + '[0]'``."""
    pieces: list[str] = []
    literal = ""
    for text, name in _fields(OUTPUT_KEY_TEMPLATE):
        literal += text
        if name == "index":
            literal += str(index)
        elif name == "instance":
            if literal:
                pieces.append(repr(literal))
            literal = ""
            pieces.append(instance_key_src_)
        elif name is not None:
            raise ValueError(f"OUTPUT_KEY_TEMPLATE: unknown field {name!r}")
    if literal:
        pieces.append(repr(literal))
    return " + ".join(pieces)


def _fields(template: str) -> Iterator[tuple[str, str | None]]:
    """``(literal text, field name or None)`` pairs of a ``str.format`` template."""
    for text, name, spec, conversion in Formatter().parse(template):
        if spec or conversion:
            raise ValueError(f"key template {template!r}: no conversion or format spec allowed")
        yield text, name


@dataclass
class ComputationGraph:
    """The CG of a skeleton: stream instances in a topological (CG) order, and each object's key.

    ``producer[o]`` is the instance that produces optimistic object ``o``.  Graphs are
    extended, never mutated in place, when a child node adds an action's streams, so
    a node can share its parent's instances (``extend`` returns a new graph).
    """

    instances: tuple[StreamInstance, ...] = ()
    keys: Mapping[str, str] = field(default_factory=dict)  # optimistic object -> CG key
    producer: Mapping[str, StreamInstance] = field(default_factory=dict)

    def key_of(self, obj: str) -> str:
        """CG key of an object: its name if initial, else the structural key of its producer's output."""
        return self.keys.get(obj, obj) if is_optimistic(obj) else obj

    def make_instance(
        self, stream: str, inputs: tuple[str, ...], outputs: tuple[str, ...]
    ) -> StreamInstance:
        return StreamInstance(
            stream, inputs, outputs, instance_key(stream, (self.key_of(i) for i in inputs))
        )

    def extend(self, new: Iterable[StreamInstance]) -> ComputationGraph:
        instances = list(self.instances)
        keys = dict(self.keys)
        producer = dict(self.producer)
        for inst in new:
            for i in inst.inputs:
                if is_optimistic(i) and i not in producer:
                    raise ValueError(
                        f"stream instance {inst} uses {i} before any instance produces it"
                    )
            instances.append(inst)
            for idx, o in enumerate(inst.outputs):
                keys[o] = output_key(inst.key, idx)
                producer[o] = inst
        return ComputationGraph(tuple(instances), keys, producer)

    def to_json(self) -> list[dict[str, object]]:
        return [
            {"stream": s.stream, "inputs": list(s.inputs), "outputs": list(s.outputs), "key": s.key}
            for s in self.instances
        ]
