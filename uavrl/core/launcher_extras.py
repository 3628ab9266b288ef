"""The launchers uavrl documents and the pyproject extra that installs each: the hint a one-line
error gives for a launcher Hydra does not find (:func:`uavrl.core.errors.config_error_line`), beside the
checks of their settings (:mod:`uavrl.shell.launchers`). It imports no other uavrl module.
"""

from __future__ import annotations

LAUNCHER_EXTRAS = {"joblib": "launchers", "submitit_local": "launchers", "submitit_slurm": "launchers", "ray": "ray"}
"""The launchers uavrl documents (``hydra/launcher=<name>``) and the pyproject extra that installs each."""


def launcher_hint(name: str) -> str:
    """What to install for a documented launcher Hydra does not find (its plugin is an extra), or ""."""
    extra = LAUNCHER_EXTRAS.get(name)
    return f" (hydra/launcher={name} is installed by pip install 'uavrl[{extra}]')" if extra else ""
