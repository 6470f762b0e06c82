"""The ``lazytamp`` sub-commands, one module each, imported on first use.

``lazytamp.server.commands.<name>`` is loaded by attribute access on this package (module
``__getattr__``), so the command table (server/cli.py) can name each command by the import
path ``lazytamp.server.commands:<name>`` and load only the command that runs.
"""

from __future__ import annotations

import importlib
from types import ModuleType


def __getattr__(name: str) -> ModuleType:
    if name.startswith("_"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return importlib.import_module(f"{__name__}.{name}")
