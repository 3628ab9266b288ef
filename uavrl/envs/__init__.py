"""TorchRL environments over trajectory-parameter space (they know nothing of the agents)."""

from uavrl.envs.design_env import DesignEnv

__all__ = ["DesignEnv"]
