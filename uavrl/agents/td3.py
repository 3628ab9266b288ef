"""TD3 (the paper's Algorithm 1): twin critics, a delayed actor, target policy smoothing (TorchRL's TD3Loss)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from uavrl.agents.base import (
    Algorithm,
    NoisyAgentConfig,
    ParamGroup,
    register_algorithm,
)
from uavrl.core.settings import setting


@dataclass(frozen=True)
class TD3Config(NoisyAgentConfig):
    policy_noise: float = setting(0.2, doc="std of the target policy smoothing noise", ge=0.0)
    noise_clip: float = setting(0.5, doc="clip of the smoothing noise", ge=0.0)
    policy_delay: int = setting(2, doc="critic updates per actor (and target) update", ge=1, le=1_000_000, integer=True)


@register_algorithm
class TD3(Algorithm):
    name = "td3"
    Config = TD3Config

    def make_loss(self, env: Any) -> Any:
        from torchrl.objectives import TD3Loss

        c = self.config
        return TD3Loss(
            self.actor,
            self.critic,
            action_spec=env.action_spec_unbatched,
            num_qvalue_nets=2,
            policy_noise=float(c.policy_noise),
            noise_clip=float(c.noise_clip),
            loss_function="l2",
            delay_actor=True,
            delay_qvalue=True,
        )

    def groups(self) -> list[ParamGroup]:
        loss = self.loss
        return [
            ParamGroup(
                "critic",
                list(loss.qvalue_network_params.flatten_keys().values()),
                self.config.lr_critic,
                1,
                lambda td: loss.value_loss(td)[0],
            ),
            ParamGroup(
                "actor",
                list(loss.actor_network_params.flatten_keys().values()),
                self.config.lr_actor,
                self.config.policy_delay,
                lambda td: loss.actor_loss(td)[0],
                after=self.target_updater.step,
            ),
        ]
