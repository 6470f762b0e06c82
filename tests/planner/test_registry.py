"""``lazytamp.planner.registry.Registry``: the one pattern for everything chosen by name, and
the registries built on it (heuristics, search routines, generic priorities)."""

from __future__ import annotations

import sys
import textwrap

import pytest

from lazytamp.planner.heuristics import HEURISTICS, MODE_ADD
from lazytamp.planner.registry import Registry
from lazytamp.planner.search import SEARCH_ROUTINES
from lazytamp.planner.search.priority import PRIORITIES, greedy_priority, weighted_priority


def test_add_get_names_and_order():
    reg: Registry[int] = Registry("colour")
    assert reg.add("red", 1) == 1
    reg.add("green", 2)
    assert reg.get("red") == 1 and reg.get("green") == 2
    assert reg.names() == ["red", "green"] == list(reg)
    assert len(reg) == 2
    assert "red" in reg and "blue" not in reg and 3 not in reg


def test_aliases_resolve_to_the_same_entry():
    reg: Registry[str] = Registry("colour")
    reg.add("red", "#f00", aliases=("rouge", "rot"))
    assert reg.get("rouge") == reg.get("rot") == reg.get("red") == "#f00"
    assert reg.canonical("rot") == "red"
    assert reg.names() == ["red"]
    assert reg.choices() == ["red", "rouge", "rot"]
    assert reg.aliases() == {"rouge": "red", "rot": "red"}
    assert "rouge" in reg


def test_register_decorator_returns_the_entry():
    reg: Registry[object] = Registry("function")

    @reg.register("f", "eff")
    def f() -> int:
        return 1

    assert reg.get("eff") is f and f() == 1


def test_duplicate_names_and_aliases_are_refused():
    reg: Registry[int] = Registry("colour")
    reg.add("red", 1, aliases=("rouge",))
    for name, aliases in [("red", ()), ("rouge", ()), ("blue", ("red",)), ("blue", ("rouge",))]:
        with pytest.raises(ValueError, match="already registered"):
            reg.add(name, 2, aliases=aliases)
    with pytest.raises(ValueError, match="already registered"):
        reg.add("blue", 2, aliases=("blue",))
    with pytest.raises(ValueError, match="already registered"):
        reg.add_path("red", "json:dumps")
    # a refused registration leaves nothing behind
    assert reg.names() == ["red"] and "blue" not in reg


def test_unknown_name_names_the_value_and_lists_the_choices():
    reg: Registry[int] = Registry("colour")
    reg.add("red", 1, aliases=("rouge",))
    reg.add("green", 2)
    with pytest.raises(ValueError) as err:
        reg.get("blu")
    assert str(err.value) == "unknown colour 'blu'; choose one of red, green (aliases: rouge)"
    with pytest.raises(ValueError, match="unknown colour 'x'; none is registered"):
        Registry[int]("colour").canonical("x")


def test_add_path_imports_the_module_only_when_chosen(tmp_path, monkeypatch):
    (tmp_path / "registry_probe_mod.py").write_text(
        textwrap.dedent(
            """
            LOADED = True
            def entry():
                return "probe"
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("registry_probe_mod", None)
    reg: Registry[object] = Registry("plugin")
    reg.add_path("probe", "registry_probe_mod:entry", aliases=("p",))
    assert "probe" in reg and reg.names() == ["probe"]
    assert "registry_probe_mod" not in sys.modules
    entry = reg.get("p")
    assert "registry_probe_mod" in sys.modules
    assert callable(entry) and entry() == "probe"
    assert reg.get("probe") is entry


def test_add_path_needs_module_and_attribute():
    reg: Registry[object] = Registry("plugin")
    for bad in ("json", "json:", ":dumps"):
        with pytest.raises(ValueError, match="is not 'module:attr'"):
            reg.add_path("x", bad)
    assert len(reg) == 0


def test_fold_case():
    reg: Registry[int] = Registry("heuristic", fold_case=True)
    reg.add("HAdd", 0, aliases=("H_ADD",))
    assert reg.names() == ["hadd"]
    assert reg.get("HADD") == reg.get("h_add") == 0
    with pytest.raises(ValueError, match="unknown heuristic 'HBlind'"):
        reg.get("HBlind")


def test_the_planner_registries():
    assert HEURISTICS.names() == ["hadd", "hmax", "hff", "goalcount"]
    assert HEURISTICS.get("h_add") == HEURISTICS.get("HAdd") == MODE_ADD
    assert HEURISTICS.get("goal-count") is None
    assert SEARCH_ROUTINES.names() == ["bfs", "beam"]
    assert PRIORITIES.names() == ["astar", "gbfs", "wastar"]
    assert PRIORITIES.get("greedy") is greedy_priority
    assert PRIORITIES.get("weighted") is weighted_priority
    with pytest.raises(ValueError, match="unknown search routine 'dfs'; choose one of bfs, beam"):
        SEARCH_ROUTINES.get("dfs")
