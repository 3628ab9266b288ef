"""A test agent for the extension tests: soft actor-critic on TorchRL's ``SACLoss``.

The actor is a ``ProbabilisticActor``: an MLP gives the loc and scale of a ``TanhNormal`` squashed onto
the action box. It explores by sampling (``ExplorationType.RANDOM``, what the collector uses), and
acts greedily under ``ExplorationType.DETERMINISTIC`` (the squashed loc), which is what uavrl's greedy
episodes use; so there is no separate exploration module and no noise schedule. The critic is the
base class's ``ValueOperator`` on (observation, action), twinned by ``SACLoss`` (``num_qvalue_nets=2``).
Three parameter groups are updated in turn on every step: the twin critics, the actor, and the
entropy temperature log(alpha); the target critics follow by a soft update after the last of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from uavrl.agents import AgentConfig, Algorithm, ParamGroup, register_algorithm
from uavrl.core.settings import setting


@dataclass(frozen=True)
class SACConfig(AgentConfig):
    """``agent.*`` of SAC (it explores by sampling its own policy: no Gaussian-noise settings)."""

    alpha_init: float = setting(1.0, doc="initial entropy temperature alpha", gt=0.0)
    lr_alpha: float = setting(3e-4, doc="learning rate of log(alpha) (Adam)", gt=0.0, le=1.0)
    target_entropy: float | None = setting(
        None, doc="entropy target of the alpha loss (null: -action dims)", optional=True
    )


@register_algorithm
class SAC(Algorithm):
    name = "sac"
    Config = SACConfig

    def make_networks(self, env: Any) -> tuple[Any, Any]:
        from tensordict.nn import InteractionType, NormalParamExtractor, TensorDictModule
        from torch import nn
        from torchrl.modules import MLP, ProbabilisticActor, TanhNormal

        spec = env.action_spec_unbatched
        hidden = list(self.config.hidden)
        net = nn.Sequential(
            MLP(out_features=2 * spec.shape[-1], num_cells=hidden, activation_class=nn.ReLU), NormalParamExtractor()
        )
        actor = ProbabilisticActor(
            TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
            in_keys=["loc", "scale"],
            out_keys=["action"],
            spec=spec,
            distribution_class=TanhNormal,
            distribution_kwargs={"low": spec.space.low, "high": spec.space.high},
            default_interaction_type=InteractionType.RANDOM,
            return_log_prob=False,
        ).to(env.device)
        _, critic = super().make_networks(env)  # ValueOperator(MLP) of (observation, action)
        return actor, critic

    def make_exploration(self, env: Any) -> tuple[Any, Any]:
        return self.actor, None  # the policy samples its own actions

    def make_loss(self, env: Any) -> Any:
        from torchrl.objectives import SACLoss

        c = self.config
        return SACLoss(
            self.actor,
            self.critic,
            num_qvalue_nets=2,
            loss_function="l2",
            alpha_init=float(c.alpha_init),
            action_spec=env.action_spec_unbatched,
            target_entropy="auto" if c.target_entropy is None else float(c.target_entropy),
            delay_actor=False,
            delay_qvalue=True,
        )

    def groups(self) -> list[ParamGroup]:
        loss, c = self.loss, self.config

        def alpha_loss(td: Any) -> torch.Tensor:
            with torch.no_grad():
                log_prob = loss.actor_loss(td)[1]["log_prob"]
            return loss.alpha_loss(log_prob).mean()

        return [
            ParamGroup(
                "critic",
                list(loss.qvalue_network_params.flatten_keys().values()),
                c.lr_critic,
                1,
                lambda td: loss.qvalue_v2_loss(td)[0],
            ),
            ParamGroup(
                "actor",
                list(loss.actor_network_params.flatten_keys().values()),
                c.lr_actor,
                1,
                lambda td: loss.actor_loss(td)[0],
            ),
            ParamGroup("alpha", [loss.log_alpha], c.lr_alpha, 1, alpha_loss, after=self.target_updater.step),
        ]
