"""One registry pattern for everything chosen by name.

Search routines (best-first, Beam_W), priorities (A*, greedy, LevinTS), heuristics (h_add,
h_max, h_ff, goal count), policies, domains and command-line commands are each a
``Registry``: a name (with optional aliases) maps to an entry, and an unknown name is a
``ValueError`` that lists the choices.  An entry may also be registered by its import path
(``"package.module:attribute"``) so that choosing one entry does not import the others (the
rearrangement domain loads pybullet; the classical planner does not need it).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator
from typing import Generic, TypeVar, cast

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one kind (``kind`` names it in error messages), chosen by name."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, T] = {}
        self._paths: dict[str, str] = {}  # name -> "module:attribute", imported on first use
        self._aliases: dict[str, str] = {}

    def add(self, name: str, entry: T, *, aliases: tuple[str, ...] = ()) -> T:
        """Register ``entry`` under ``name`` (and ``aliases``); a name is registered once."""
        self._claim(name, aliases)
        self._entries[name] = entry
        return entry

    def add_path(self, name: str, path: str, *, aliases: tuple[str, ...] = ()) -> None:
        """Register the entry at ``path`` ("module:attribute"), imported when first chosen."""
        if ":" not in path:
            raise ValueError(f"{self.kind} {name!r}: import path {path!r} is not 'module:attr'")
        self._claim(name, aliases)
        self._paths[name] = path

    def register(self, name: str, *aliases: str) -> Callable[[T], T]:
        """Decorator form of ``add``."""

        def deco(entry: T) -> T:
            return self.add(name, entry, aliases=aliases)

        return deco

    def canonical(self, name: str) -> str:
        """The registered name that ``name`` (a name or an alias) stands for."""
        name = self._aliases.get(name, name)
        if name not in self._entries and name not in self._paths:
            raise ValueError(
                f"unknown {self.kind} {name!r}; choose one of {', '.join(self.names())}"
            )
        return name

    def get(self, name: str) -> T:
        """The entry registered under ``name`` (or an alias); ValueError naming the choices."""
        name = self.canonical(name)
        if name not in self._entries:
            module, _, attr = self._paths[name].partition(":")
            self._entries[name] = cast(T, getattr(importlib.import_module(module), attr))
        return self._entries[name]

    def names(self) -> list[str]:
        """The registered names (not the aliases), in registration order."""
        return list(dict.fromkeys([*self._entries, *self._paths]))

    def choices(self) -> list[str]:
        """Every name a user may give: the names and the aliases."""
        return [*self.names(), *self._aliases]

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and (
            self._aliases.get(name, name) in self._entries
            or self._aliases.get(name, name) in self._paths
        )

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def _claim(self, name: str, aliases: tuple[str, ...]) -> None:
        for n in (name, *aliases):
            if n in self:
                raise ValueError(f"{self.kind} {n!r} is already registered")
        for alias in aliases:
            self._aliases[alias] = name
