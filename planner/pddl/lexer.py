"""Tokeniser and S-expression reader for PDDL and PDDLStream text.

Paper, Section "Background: PDDL and PDDLStream": domains, problems and stream
declarations are all written as S-expressions.  This module turns text into a
tree of ``SList`` / ``Sym`` nodes that remember their character offset, so that
the parser (``lazytamp.planner.pddl.parser``) can report ``file:line:col`` for every
error.  Tokenising is one pass of a compiled regular expression over the whole
text (no per-character Python loop); names are lower-cased here (PDDL is
case-insensitive) and ``;`` comments are dropped.
"""

from __future__ import annotations

import re
from bisect import bisect_left

from lazytamp.planner.deadline import Interrupted, StopCheck
from lazytamp.planner.pddl.model import Location, PDDLError

# One alternative per token kind: parenthesis, comment (skipped), any other run of
# non-space, non-paren, non-';' characters.
_TOKEN_RE = re.compile(r"[()]|;[^\n]*|[^\s();]+")
_NEWLINE_RE = re.compile(r"\n")
_BLANK_RE = re.compile(r"[^\S\n]*")  # white space within a line


class Sym:
    """A symbol token (name, variable, keyword or number), lower-cased, with its offset."""

    __slots__ = ("text", "pos")

    def __init__(self, text: str, pos: int) -> None:
        self.text = text
        self.pos = pos

    def __repr__(self) -> str:
        return f"Sym({self.text!r}@{self.pos})"


class SList:
    """A parenthesised list; ``pos`` is the offset of '(' and ``end`` that of ')'."""

    __slots__ = ("items", "pos", "end")

    def __init__(self, pos: int) -> None:
        self.items: list[Sym | SList] = []
        self.pos = pos
        self.end = pos

    def __repr__(self) -> str:
        return f"SList({self.items!r}@{self.pos})"


Node = Sym | SList


class Source:
    """A text with its file name; maps offsets to 1-based (line, column) locations."""

    def __init__(self, text: str, file: str = "<string>") -> None:
        self.text = text
        self.file = file
        self._newlines = [m.start() for m in _NEWLINE_RE.finditer(text)]

    def loc(self, pos: int) -> Location:
        nl = self._newlines
        i = bisect_left(nl, pos)  # number of newlines strictly before pos
        start = nl[i - 1] + 1 if i else 0
        return Location(self.file, i + 1, pos - start + 1)

    def end_loc(self) -> Location:
        return self.loc(len(self.text))


def read(source: Source, should_stop: StopCheck | None = None) -> list[Node]:
    """Read every top-level S-expression of ``source``.

    Raises ``PDDLError`` for a ')' without a matching '(' (at that ')') and for a
    '(' that is never closed (at that '('); ``Interrupted`` when ``should_stop`` (asked every
    few thousand tokens) returns True.
    """
    top: list[Node] = []
    items = top
    stack: list[tuple[list[Node], SList]] = []
    text = source.text
    folded = text.lower()
    # a few non-ASCII letters change length when lowered: then lower per token
    lowered = folded if len(folded) == len(text) else None
    for k, m in enumerate(_TOKEN_RE.finditer(text if lowered is None else lowered)):
        if not k & 8191 and should_stop is not None and should_stop():
            raise Interrupted("reading PDDL text")
        tok = m.group()
        c = tok[0]
        if c == "(":
            node = SList(m.start())
            items.append(node)
            stack.append((items, node))
            items = node.items
        elif c == ")":
            if not stack:
                raise PDDLError(
                    "unbalanced parentheses: ')' without a matching '('", source.loc(m.start())
                )
            items, node = stack.pop()
            node.end = m.start()
        elif c != ";":
            items.append(Sym(tok if lowered is not None else tok.lower(), m.start()))
    if stack:
        # Report the innermost unclosed '('; when an inner list lost its ')', the
        # outermost list swallows the rest of the file, so point at a list that starts
        # a line inside another list's body when that is more telling.
        _, node = stack[-1]
        hint = _likely_unclosed(source, stack)
        where = source.loc(node.pos)
        msg = (
            f"unbalanced parentheses: '(' opened at {where.line}:{where.col} is never closed "
            "(unexpected end of file)"
        )
        if hint is not None and hint is not node:
            h = source.loc(hint.pos)
            msg += f"; the list opened at {h.line}:{h.col} is the likely culprit"
        raise PDDLError(msg, where)
    return top


def _likely_unclosed(source: Source, stack: list[tuple[list[Node], SList]]) -> SList | None:
    """Guess which list lost its ')': the first list below the outermost open one that
    swallowed a list beginning a line at an indentation not deeper than its own.  Linear in
    the lists read (a text of 100,000 unclosed '(' on one line took seconds when each
    indentation sliced its line)."""
    text = source.text

    def indent(pos: int) -> tuple[int, bool]:
        col = source.loc(pos).col - 1  # characters before pos on its line
        start = pos - col
        return col, _BLANK_RE.match(text, start, pos).end() == pos  # type: ignore[union-attr]  # the pattern matches the empty string

    todo = [c for c in reversed(stack[0][1].items) if isinstance(c, SList)]
    while todo:  # depth first, in text order
        node = todo.pop()
        col, _ = indent(node.pos)
        for child in node.items:
            if isinstance(child, SList):
                ccol, starts_line = indent(child.pos)
                if starts_line and ccol <= col:
                    return node
        todo.extend(c for c in reversed(node.items) if isinstance(c, SList))
    return None
