"""Heavy libraries imported on first use: composing and validating a config pays no torch.

``import torch`` alone takes about 2 s (docs/performance.md, "Start-up"), more than every other
import of an entry point together, and most refusals of bad input (an unknown key, a value out of
range) and ``--help`` / ``--cfg job`` need none of it. A module on that path binds the name with

    torch = lazy_import("torch", globals())

instead of ``import torch``: the first attribute read (``torch.float64``, ``torch.tensor(...)``)
imports torch and rebinds the module's global to the real module, so every later use is a plain
global lookup (no cost on the hot path). Names used only in annotations (``Tensor``) are imported
under ``typing.TYPE_CHECKING``. ``tests/test_startup.py`` checks that a refusal and ``--help`` of
every entry point import no torch.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any


class LazyModule:
    """Stands for module ``name`` bound as ``alias`` in ``namespace`` until an attribute is read."""

    def __init__(self, name: str, namespace: dict[str, Any], alias: str) -> None:
        object.__setattr__(self, "_lazy", (name, namespace, alias))

    def _load(self) -> ModuleType:
        name, namespace, alias = object.__getattribute__(self, "_lazy")
        module = importlib.import_module(name)
        if namespace.get(alias) is self:
            namespace[alias] = module
        return module

    def __getattr__(self, attr: str) -> Any:
        return getattr(self._load(), attr)

    def __setattr__(self, attr: str, value: Any) -> None:
        setattr(self._load(), attr, value)

    def __repr__(self) -> str:
        return f"<lazy module {object.__getattribute__(self, '_lazy')[0]!r}>"


def lazy_import(name: str, namespace: dict[str, Any], alias: str | None = None) -> Any:
    """Module ``name`` as a stand-in that imports it on first use (``alias``: the global it is
    bound to in ``namespace``, default the last part of ``name``)."""
    return LazyModule(name, namespace, alias or name.rpartition(".")[2])
