"""Every use of Hydra's internals, in one place: the only module allowed to import ``hydra._internal``
(tests/test_architecture.py checks it).

The command shell validates every job of a sweep before any runs, and names a sweep's jobs as
Hydra will launch them; Hydra's public API composes one config at a time, so four of its internal
pieces are borrowed. Each has a contract test (tests/test_hydra_adapter.py) that fails if a Hydra
upgrade changes what it does:

* :func:`apply_overrides`: overrides applied to an already composed config, as Hydra applies a
  sweep job's overrides over the config it composed once;
* :func:`overrides_dirname`: ``hydra.job.override_dirname`` of a job (``a=1,b=x``);
* :func:`config_loader`: the loader a ``glob(...)`` sweep needs to list a config group's options;
* :func:`split_sweep`: the basic sweeper's jobs of a parsed sweep, in its order.

Hydra is imported inside the functions: importing this module costs nothing at start-up.
"""

from __future__ import annotations

from typing import Any

__all__ = ["apply_overrides", "config_loader", "overrides_dirname", "split_sweep"]


def apply_overrides(overrides: list[Any], cfg: Any) -> None:
    """Apply parsed ``overrides`` (Hydra ``Override`` objects) to the composed ``cfg`` in place,
    with Hydra's rules (``key=value``, ``+key=value``, ``++key=value``, ``~key``)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    ConfigLoaderImpl._apply_overrides_to_config(overrides, cfg)  # noqa: SLF001


def overrides_dirname(overrides: list[Any], kv_sep: str, item_sep: str, exclude_keys: list[str]) -> str:
    """The ``hydra.job.override_dirname`` Hydra gives a job of these parsed ``overrides``."""
    from hydra._internal.config_loader_impl import get_overrides_dirname

    return get_overrides_dirname(overrides=overrides, kv_sep=kv_sep, item_sep=item_sep, exclude_keys=exclude_keys)


def config_loader(config_dir: str) -> Any:
    """Hydra's config loader over ``config_dir`` (what the override parser needs to expand a
    ``glob(...)`` of a config group's options)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.utils import create_config_search_path

    return ConfigLoaderImpl(config_search_path=create_config_search_path(config_dir))


def split_sweep(overrides: list[Any]) -> list[list[str]]:
    """The override list of every job Hydra's basic sweeper launches for parsed ``overrides``, in
    its order (the cartesian product of the swept values, the last override varying fastest)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    return [list(job) for batch in BasicSweeper.split_arguments(overrides, None) for job in batch]
