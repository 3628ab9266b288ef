"""Agents over the design MDP: one module each, registered by ``agent.name``.

Built in: ``td3`` (:mod:`uavrl.agents.td3`), ``ddpg`` (:mod:`uavrl.agents.ddpg`). A new agent is one
module with an :class:`Algorithm` subclass decorated with :func:`register_algorithm`, plus one YAML
(docs/extending.md). TorchRL is imported only when an agent is built.
"""

from uavrl.agents.base import (
    ALGORITHMS,
    AgentConfig,
    Algorithm,
    NoisyAgentConfig,
    ParamGroup,
    make_algorithm,
    register_algorithm,
)
from uavrl.agents.ddpg import DDPG
from uavrl.agents.td3 import TD3, TD3Config

__all__ = [
    "ALGORITHMS",
    "DDPG",
    "TD3",
    "AgentConfig",
    "Algorithm",
    "NoisyAgentConfig",
    "ParamGroup",
    "TD3Config",
    "make_algorithm",
    "register_algorithm",
]
