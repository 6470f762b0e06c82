"""Integers at the API's edge are SQLite's: 64-bit, ``-2**63 .. 2**63 - 1``.

SQLite stores an ``INTEGER`` in at most 8 bytes, and Python's ``sqlite3`` refuses to bind a
larger int (``OverflowError``).  So every integer a client sends is bounded where it enters:

- the body models use ``Int64`` / ``Seed`` (server/models.py): a 422 naming the field;
- a parameter of a route (path, query) too large for SQLite makes ``sqlite3`` raise
  ``OverflowError`` when it is bound; ``out_of_range`` turns that into the client's error
  (server/errors.py answers it so): a 404 when a path segment is a decimal integer beyond 64
  bits (no id is that large), else a 422 naming the query parameters that are.  It knows no
  route, so a route added later is covered without an edit of its own, and a string that
  merely looks like a large number (a scene key of digits) is never refused: only an
  integer that actually overflowed is.
"""

from __future__ import annotations

import re
import types
import typing
from typing import Annotated, Any
from urllib.parse import parse_qsl

from pydantic import Field
from starlette.types import Scope

INT64_MIN = -(2**63)
INT64_MAX = 2**63 - 1
INT64_RANGE = f"{INT64_MIN} .. {INT64_MAX}"

Int64 = Annotated[int, Field(ge=INT64_MIN, le=INT64_MAX, strict=True)]
"""An integer SQLite can store (a JSON integer: ``true`` or ``"5"`` is refused, as the
schema says)."""

Seed = Annotated[int, Field(ge=0, le=INT64_MAX, strict=True)]
"""A random seed: ``numpy.random.default_rng`` takes non-negative integers only (the
planner's ``random.Random`` takes any), and SQLite stores up to ``2**63 - 1``."""

_DECIMAL = re.compile(r"\s*[+-]?0*([0-9]+)\s*")


def beyond_64_bits(text: str) -> bool:
    """Whether ``text`` is a decimal integer (as a path or a query would carry one) that no
    64-bit integer equals.  Long digit strings are judged by their length, never converted."""
    match = _DECIMAL.fullmatch(text)
    if match is None:
        return False
    digits = match.group(1)
    if len(digits) > 19:
        return True
    return not INT64_MIN <= int(text) <= INT64_MAX


def holds_int(annotation: Any) -> bool:
    """Whether a type is ``int`` or has one inside (``int | None``, ``list[int]``); not bool."""
    if annotation is int:
        return True
    return any(holds_int(a) for a in typing.get_args(annotation)) and typing.get_origin(
        annotation
    ) in (typing.Union, types.UnionType, list, set, frozenset)


def out_of_range(scope: Scope) -> tuple[int, str] | None:
    """The client's error for an ``OverflowError`` met while serving ``scope``: (404, ...) when
    a path segment is an integer beyond 64 bits, (422, naming them) when query values are;
    None when the request holds no such integer (the overflow is then a bug of ours)."""
    for segment in str(scope.get("path", "")).split("/"):
        if beyond_64_bits(segment):
            return 404, f"not found: {segment[:40]} is beyond 64 bits, and no id is"
    query = scope.get("query_string", b"").decode("latin-1")
    names = [n for n, v in parse_qsl(query, keep_blank_values=True) if beyond_64_bits(v)]
    if names:
        where = ", ".join(f"query.{n}" for n in names)
        return 422, f"{where}: out of range: integers are 64-bit ({INT64_RANGE})"
    return None
