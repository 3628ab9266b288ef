"""Extensions from outside the package: trajectory families, problems, agents and optimisers.

A plugin is a Python module that registers its classes on import (``@register_curve``,
``@register_problem``, ``@register_algorithm``, ``@register_optimizer``). uavrl imports, before it
composes any config:

* the modules named in ``$UAVRL_PLUGINS`` (comma-separated, importable from ``sys.path``), and
* the entry points of the group ``uavrl.core.plugins`` of installed packages
  (``[project.entry-points."uavrl.core.plugins"] mine = "my_package.my_module"``).

The plugin's YAML (``curve/mine.yaml`` ...) lives in a config folder of its own, added with
``hydra.searchpath=[file:///path/to/conf]``. See docs/extending.md.
"""

from __future__ import annotations

import importlib
import os
from importlib.metadata import entry_points

from uavrl.core.errors import ConfigError, squash

_LOADED: set[str] = set()


def plugin_modules() -> list[str]:
    """The module names to import: ``$UAVRL_PLUGINS`` first, then the ``uavrl.core.plugins`` entry points."""
    names = [n.strip() for n in os.environ.get("UAVRL_PLUGINS", "").split(",") if n.strip()]
    names += [ep.value.split(":")[0] for ep in entry_points(group="uavrl.core.plugins")]
    return list(dict.fromkeys(names))


def load_plugins() -> list[str]:
    """Import every plugin module once; ConfigError (one line) if one cannot be imported."""
    for name in plugin_modules():
        if name in _LOADED:
            continue
        try:
            importlib.import_module(name)
        except SystemExit as exc:  # a plugin must not end the process that imports it
            raise ConfigError(
                f"plugin {name!r} (UAVRL_PLUGINS / entry point uavrl.core.plugins) called "
                f"sys.exit({exc.code!r}) while it was imported: a plugin module only registers "
                "its classes"
            ) from None
        except Exception as exc:  # the plugin's own error, whatever it is, on one line
            raise ConfigError(
                f"plugin {name!r} (UAVRL_PLUGINS / entry point uavrl.core.plugins) failed to import: "
                f"{type(exc).__name__}: {squash(exc)}"
            ) from None
        _LOADED.add(name)
    return sorted(_LOADED)
