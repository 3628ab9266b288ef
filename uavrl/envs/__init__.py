"""TorchRL environments over trajectory-parameter space (they know nothing of the agents).

``DesignEnv`` is imported lazily (it needs TorchRL); :class:`~uavrl.envs.env_settings.EnvSettings` is light.
"""

from __future__ import annotations

from typing import Any

__all__ = ["DesignEnv", "EnvSettings", "make_env"]


def __getattr__(name: str) -> Any:
    if name in ("DesignEnv", "make_env"):
        from uavrl.envs import design_env

        return getattr(design_env, name)
    if name == "EnvSettings":
        from uavrl.envs.env_settings import EnvSettings

        return EnvSettings
    raise AttributeError(name)
