"""A JSON codec for the concrete values of stream evaluations (never pickle).

Paper, Section "Background: PDDL and PDDLStream": a stream's black-box procedure maps input
values to output values (poses, grasps, configurations, trajectories).  Φ keeps a few of the
outputs that succeeded with their inputs (``lazytamp.planner.lazy.replay``), in memory and in
the store, so a later run can replay them; a store must be able to read them back in another
process without running code it did not write, so values are written as tagged JSON:

    None -> ["n"]          bool -> ["b", true]        int -> ["i", 3]
    float -> ["f", 0.25]   (non-finite: ["f", "inf"], ["f", "-inf"], ["f", "nan"])
    str -> ["s", "b1"]     tuple -> ["t", [...]]      list -> ["l", [...]]
    numpy array or scalar (bool, int, uint, float dtypes) -> ["a", dtype, shape, base64 bytes]
    a domain's type -> ["x", tag, encoded payload]  (a ``ValueHook``)

Floats keep every bit (Python writes the shortest repr that reads back to the same double);
arrays keep their bytes, so equal values encode to equal strings and a sample's inputs can
be compared with a run's by their encodings.  A domain whose values are its own classes (a
pose, a grasp) registers one ``ValueHook`` per class (its plugin's ``value_hooks``): the hook
turns a value into something this codec encodes (a tuple of floats, other hooked values) and
back.  Types are matched exactly (a subclass is not its base).  Any other value (a dict, an
object without a hook) is refused with ``UnsupportedValue``, naming its type: such samples are
not kept, nothing is guessed.
"""

from __future__ import annotations

import base64
import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

_ARRAY_KINDS = "biuf"  # numpy dtype kinds the codec writes: bool, int, unsigned, float


class UnsupportedValue(ValueError):
    """A value the codec cannot write (its type has no tag and no domain hook)."""


@dataclass(frozen=True)
class ValueHook:
    """How a domain's value type is written: ``encode(value)`` returns something the codec
    encodes (tuples, floats, arrays, other hooked values), ``decode`` turns that back into the
    value.  ``tag`` names the type in the JSON (unique per codec)."""

    tag: str
    type: type
    encode: Callable[[Any], Any]
    decode: Callable[[Any], Any]


class ValueCodec:
    """Tagged JSON for stream values: the built-in types of the module docstring plus the
    domain's ``hooks``."""

    def __init__(self, hooks: Iterable[ValueHook] = ()) -> None:
        self._by_type: dict[type, ValueHook] = {}
        self._by_tag: dict[str, ValueHook] = {}
        for hook in hooks:
            if hook.tag in self._by_tag or hook.type in self._by_type:
                raise ValueError(f"value hook {hook.tag!r} ({hook.type.__name__}) given twice")
            self._by_type[hook.type] = hook
            self._by_tag[hook.tag] = hook

    def dumps(self, value: Any) -> str:
        """``value`` as compact tagged JSON; ``UnsupportedValue`` for a type it cannot write."""
        return json.dumps(self.encode(value), separators=(",", ":"), allow_nan=False)

    def loads(self, text: str) -> Any:
        """The value ``dumps`` wrote; ``ValueError`` for text it did not write."""
        return self.decode(json.loads(text))

    def encode(self, value: Any) -> Any:
        """``value`` as a tagged JSON-safe structure (module docstring)."""
        kind = type(value)
        if value is None:
            return ["n"]
        if kind is bool:
            return ["b", value]
        if kind is int:
            return ["i", value]
        if kind is float:
            return ["f", value if math.isfinite(value) else repr(value)]
        if kind is str:
            return ["s", value]
        if kind is tuple:
            return ["t", [self.encode(v) for v in value]]
        if kind is list:
            return ["l", [self.encode(v) for v in value]]
        hook = self._by_type.get(kind)
        if hook is not None:
            return ["x", hook.tag, self.encode(hook.encode(value))]
        if isinstance(value, (np.ndarray, np.generic)) and value.dtype.kind in _ARRAY_KINDS:
            arr = np.asarray(value)  # a scalar stays 0-d (np.ascontiguousarray makes it 1-d)
            if not arr.flags.c_contiguous:
                arr = arr.copy(order="C")
            data = base64.b64encode(arr.tobytes()).decode("ascii")
            return ["a", arr.dtype.str, list(arr.shape), data]
        raise UnsupportedValue(
            f"no codec for a value of type {kind.__module__}.{kind.__qualname__}"
            " (a domain type needs a ValueHook on its plugin)"
        )

    def decode(self, data: Any) -> Any:
        """The value of a tagged structure that ``encode`` made."""
        try:
            tag = data[0]
            if tag == "n":
                return None
            if tag in ("b", "i", "s"):
                return {"b": bool, "i": int, "s": str}[tag](data[1])
            if tag == "f":
                return float(data[1])
            if tag == "t":
                return tuple(self.decode(v) for v in data[1])
            if tag == "l":
                return [self.decode(v) for v in data[1]]
            if tag == "x":
                return self._by_tag[data[1]].decode(self.decode(data[2]))
            if tag == "a":
                dtype, shape, raw = np.dtype(data[1]), tuple(data[2]), data[3]
                arr = np.frombuffer(base64.b64decode(raw), dtype=dtype).reshape(shape).copy()
                return arr[()] if not shape else arr
        except (KeyError, IndexError, TypeError) as exc:
            raise ValueError(f"not a value this codec wrote: {_short(data)}") from exc
        raise ValueError(f"unknown value tag in {_short(data)}")


def _short(data: Any, limit: int = 80) -> str:
    text = repr(data)
    return text if len(text) <= limit else text[: limit - 3] + "..."


DEFAULT_CODEC = ValueCodec()
"""The codec without domain hooks (a problem whose values are numbers, strings, tuples, arrays)."""
