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
import importlib.util
from types import ModuleType
from typing import Any

from uavrl.core import interrupt
from uavrl.core.errors import ConfigError


class LazyModule:
    """Stands for module ``name`` bound as ``alias`` in ``namespace`` until an attribute is read."""

    def __init__(self, name: str, namespace: dict[str, Any], alias: str) -> None:
        object.__setattr__(self, "_lazy", (name, namespace, alias))

    def _load(self) -> ModuleType:
        name, namespace, alias = object.__getattribute__(self, "_lazy")
        # a SIGINT / SIGTERM during the import is raised once the module is whole: an exception out
        # of the middle of torch's import leaves its C++ half-initialised and the process may abort
        # (SIGABRT) at exit instead of ending with the one-line message and 130
        with interrupt.deferred():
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


def installed(module: str) -> bool:
    """Whether ``module`` can be imported (found on the path; nothing is imported)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require(module: str, extra: str, what: str) -> None:
    """Refuse ``what`` (a choice on the command line: ``logger=wandb``) when the optional package
    ``module`` is not installed: one ConfigError line naming the extra that installs it
    (``pip install 'uavrl[<extra>]'``; pyproject.toml's ``[project.optional-dependencies]``).
    Nothing is imported: the check costs a look at the path, so validation stays import-free."""
    if not installed(module):
        raise ConfigError(
            f"{what} needs the optional package {module}, which is not installed: "
            f"pip install 'uavrl[{extra}]' (or 'uavrl[all]')"
        )
