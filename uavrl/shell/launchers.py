"""The settings of Hydra's launchers (``hydra.launcher.*``), checked with the jobs of a sweep.

Hydra's launcher plugins read their settings only when they start the sweep, and a bad one ends in
the launcher's own traceback after the jobs were validated (joblib's ``n_jobs=0``, a negative
timeout). :func:`check_launcher` checks the numeric settings of the launchers uavrl documents
(joblib, submitit_local, submitit_slurm) against what each launcher accepts, one line naming the key.
"""

from __future__ import annotations

from typing import Any

from uavrl.core.errors import ConfigError, check_range
from uavrl.core.launcher_extras import LAUNCHER_EXTRAS, launcher_hint  # noqa: F401 (their former home)

_SUBMITIT = {  # field: (lowest value, lowest value excluded)
    "timeout_min": (0, True),
    "cpus_per_task": (1, False),
    "gpus_per_node": (0, False),
    "tasks_per_node": (1, False),
    "mem_gb": (0, True),
    "nodes": (1, False),
    "signal_delay_s": (0, False),
    "max_num_timeout": (0, False),
    "array_parallelism": (1, False),
    "cpus_per_gpu": (1, False),
    "gpus_per_task": (0, False),
}
_BOUNDS: dict[str, dict[str, tuple[float, bool]]] = {
    "JoblibLauncher": {"timeout": (0, True)},
    "LocalLauncher": _SUBMITIT,
    "SlurmLauncher": _SUBMITIT,
}
_FLOATS = {"timeout", "mem_gb"}
"""Fields that take a fraction (the others count processes, nodes, minutes)."""


def check_launcher(launcher: Any) -> None:
    """Check the numeric ``hydra.launcher.*`` settings of a composed launcher node (a mapping with
    ``_target_``); None (unset) is always allowed. Raises ConfigError (one line) naming the key."""
    if not hasattr(launcher, "get"):
        return
    kind = str(launcher.get("_target_") or "").rpartition(".")[2]
    if kind == "JoblibLauncher":
        n_jobs = launcher.get("n_jobs")
        if n_jobs is not None and check_range("hydra.launcher.n_jobs", n_jobs, integer=True) == 0:
            raise ConfigError(
                "hydra.launcher.n_jobs=0 has no meaning: allowed a number of processes >= 1, "
                "or -1 (every core), -2 (all but one) ..."
            )
    for name, (low, low_open) in _BOUNDS.get(kind, {}).items():
        value = launcher.get(name)
        if value is not None:
            check_range(f"hydra.launcher.{name}", value, low, low_open=low_open, integer=name not in _FLOATS)
