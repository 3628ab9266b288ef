"""DDPG: one critic, the actor and the targets updated on every step (TorchRL's DDPGLoss)."""

from __future__ import annotations

from typing import Any

from uavrl.agents.base import Algorithm, ParamGroup, register_algorithm


@register_algorithm
class DDPG(Algorithm):
    name = "ddpg"

    def make_loss(self, env: Any) -> Any:
        from torchrl.objectives import DDPGLoss

        return DDPGLoss(self.actor, self.critic, loss_function="l2", delay_actor=True, delay_value=True)

    def groups(self) -> list[ParamGroup]:
        loss = self.loss
        return [
            ParamGroup(
                "critic",
                list(loss.value_network_params.flatten_keys().values()),
                self.config.lr_critic,
                1,
                lambda td: loss.loss_value(td)[0],
            ),
            ParamGroup(
                "actor",
                list(loss.actor_network_params.flatten_keys().values()),
                self.config.lr_actor,
                1,
                lambda td: loss.loss_actor(td)[0],
                after=self.target_updater.step,
            ),
        ]
