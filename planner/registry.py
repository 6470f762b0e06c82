"""One registry pattern for everything chosen by name.

Search routines (best-first, Beam_W), priorities (A*, greedy, LevinTS), heuristics (h_add,
h_max, h_ff, goal count), policies, domains and command-line commands are each a
``Registry``: a name (with optional aliases) maps to an entry, and an unknown name is a
``ValueError`` that names the bad value and lists the choices.  An entry may also be
registered by its import path (``"package.module:attribute"``) so that choosing one entry
does not import the others (the rearrangement domain loads pybullet; the classical planner
does not need it).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator
from typing import Generic, TypeVar, cast

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one kind (``kind`` names it in error messages), chosen by name.

    With ``fold_case`` a name is looked up in lower case (``"HAdd"`` finds ``"hadd"``);
    names and aliases are then registered in lower case too.
    """

    def __init__(self, kind: str, *, fold_case: bool = False) -> None:
        self.kind = kind
        self.fold_case = fold_case
        self._entries: dict[str, T] = {}
        self._paths: dict[str, str] = {}  # name -> "module:attribute", imported on first use
        self._aliases: dict[str, str] = {}  # alias -> name
        self._order: list[str] = []  # names in registration order

    def add(self, name: str, entry: T, *, aliases: tuple[str, ...] = ()) -> T:
        """Register ``entry`` under ``name`` (and ``aliases``); a name is registered once."""
        name = self._claim(name, aliases)
        self._entries[name] = entry
        return entry

    def add_path(self, name: str, path: str, *, aliases: tuple[str, ...] = ()) -> None:
        """Register the entry at ``path`` ("module:attribute"), imported when first chosen."""
        module, _, attr = path.partition(":")
        if not module or not attr:
            raise ValueError(f"{self.kind} {name!r}: import path {path!r} is not 'module:attr'")
        name = self._claim(name, aliases)
        self._paths[name] = path

    def register(self, name: str, *aliases: str) -> Callable[[T], T]:
        """Decorator form of ``add``: ``@REGISTRY.register("name", "alias", ...)``."""

        def deco(entry: T) -> T:
            return self.add(name, entry, aliases=aliases)

        return deco

    def canonical(self, name: str) -> str:
        """The registered name that ``name`` (a name or an alias) stands for."""
        found = self._lookup(name)
        if found is None:
            raise ValueError(f"unknown {self.kind} {name!r}; {self._choices_text()}")
        return found

    def get(self, name: str) -> T:
        """The entry registered under ``name`` (or an alias); ValueError naming the choices."""
        name = self.canonical(name)
        if name not in self._entries:
            module, _, attr = self._paths[name].partition(":")
            self._entries[name] = cast(T, getattr(importlib.import_module(module), attr))
        return self._entries[name]

    def names(self) -> list[str]:
        """The registered names (not the aliases), in registration order."""
        return list(self._order)

    def aliases(self) -> dict[str, str]:
        """Each alias and the name it stands for."""
        return dict(self._aliases)

    def choices(self) -> list[str]:
        """Every name a user may give: the names and the aliases."""
        return [*self._order, *self._aliases]

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and self._lookup(name) is not None

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._order)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, names={self._order!r})"

    def _key(self, name: str) -> str:
        return name.lower() if self.fold_case else name

    def _lookup(self, name: str) -> str | None:
        key = self._key(name)
        key = self._aliases.get(key, key)
        return key if key in self._entries or key in self._paths else None

    def _choices_text(self) -> str:
        text = f"choose one of {', '.join(self._order)}" if self._order else "none is registered"
        if self._aliases:
            text += f" (aliases: {', '.join(self._aliases)})"
        return text

    def _claim(self, name: str, aliases: tuple[str, ...]) -> str:
        """Reserve ``name`` and ``aliases`` (ValueError if one is taken); the stored name."""
        keys = [self._key(n) for n in (name, *aliases)]
        for key in keys:
            if key in self or keys.count(key) > 1:
                raise ValueError(f"{self.kind} {key!r} is already registered")
        name, *rest = keys
        self._order.append(name)
        for alias in rest:
            self._aliases[alias] = name
        return name
