"""Factories that compose TorchRL pieces into the paper's agents (TD3, DDPG), one per component.

``train.py`` reads top to bottom like TorchRL's ``sota-implementations/td3``: make the
environment, the agent, the loss, the collector, the replay buffer and the optimisers here.
Registries map config names to code: ``AGENTS`` (``conf/agent/``), ``LOGGERS`` (``conf/logger/``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.modules import MLP, AdditiveGaussianModule, TanhModule, ValueOperator
from torchrl.objectives import DDPGLoss, LossModule, SoftUpdate, TD3Loss

from uavrl.config import Physics, check_keys
from uavrl.envs import DesignEnv
from uavrl.errors import ConfigError, check_choice, check_range
from uavrl.problems import Problem

AGENT_KEYS = {
    "td3": {"name", "hidden", "lr_actor", "lr_critic", "batch_size", "buffer_size", "sigma", "tau", "gamma",
            "policy_noise", "noise_clip", "policy_delay"},
    "ddpg": {"name", "hidden", "lr_actor", "lr_critic", "batch_size", "buffer_size", "sigma", "tau", "gamma"},
}
LOGGERS = ("csv", "wandb", "none")


def check_agent(cfg: DictConfig) -> None:
    """Validate ``agent.*`` (keys and ranges) before anything runs."""
    name = check_choice("agent.name", cfg.agent.name, AGENT_KEYS)
    check_keys(cfg.agent, "agent.", AGENT_KEYS[name])
    for key in ("lr_actor", "lr_critic", "sigma", "tau"):
        check_range(f"agent.{key}", cfg.agent[key], low=0.0, low_open=True)
    check_range("agent.gamma", cfg.agent.gamma, low=0.0, high=1.0)
    check_range("agent.batch_size", cfg.agent.batch_size, low=1, integer=True)
    check_range("agent.buffer_size", cfg.agent.buffer_size, low=1, integer=True)
    if name == "td3":
        check_range("agent.policy_delay", cfg.agent.policy_delay, low=1, integer=True)
        check_range("agent.policy_noise", cfg.agent.policy_noise, low=0.0)
        check_range("agent.noise_clip", cfg.agent.noise_clip, low=0.0)
    if not list(cfg.agent.hidden) or any(int(h) < 1 for h in cfg.agent.hidden):
        raise ConfigError(f"agent.hidden={list(cfg.agent.hidden)}: allowed a non-empty list of positive sizes")


def make_environment(phys: Physics, problem: Problem, cfg: DictConfig, batch: int | None = None,
                     seed: int = 0, start: str | None = None) -> DesignEnv:
    """The parameter-space env at the training resolution (``env.grid_n``, ``env.dt``)."""
    e = cfg.env
    check_keys(e, "env.", {"batch_size", "n_steps", "step", "start", "grid_n", "dt"})
    spec = dataclasses.replace(phys.coverage, grid_n=e.grid_n, dt=e.dt)
    box = torch.tensor([[cfg.curve.box[n][0] for n in phys.curve.param_names],
                        [cfg.curve.box[n][1] for n in phys.curve.param_names]], dtype=torch.float64)
    bs = int(check_range("env.batch_size", e.batch_size, low=1, integer=True)) if batch is None else batch
    return DesignEnv(phys.curve, problem, box, phys.energy, spec, n_steps=e.n_steps, step=e.step,
                     start=start or e.start, start_params=phys.params[0], batch_size=(bs,),
                     device=phys.device, seed=seed)


@dataclass
class Agent:
    """The greedy actor, the exploration policy and the critic(s)."""

    actor: TensorDictSequential
    explore: TensorDictSequential
    qvalue: ValueOperator


def make_agent(env: DesignEnv, cfg: DictConfig) -> Agent:
    """Actor = MLP -> tanh onto the action box; critic = MLP(observation, action); Gaussian exploration."""
    a = cfg.agent
    spec = env.action_spec_unbatched
    hidden = [int(h) for h in a.hidden]
    actor_net = MLP(out_features=2, num_cells=hidden, activation_class=nn.ReLU)
    actor = TensorDictSequential(
        TensorDictModule(actor_net, in_keys=["observation"], out_keys=["param"]),
        TanhModule(in_keys=["param"], out_keys=["action"], spec=spec),
    )
    qvalue = ValueOperator(MLP(out_features=1, num_cells=hidden, activation_class=nn.ReLU),
                           in_keys=["observation", "action"])
    with torch.no_grad():  # initialise lazy layers
        td = env.fake_tensordict()
        actor(td)
        qvalue(td)
    noise = AdditiveGaussianModule(spec=spec, sigma_init=float(a.sigma), sigma_end=float(a.sigma),
                                   annealing_num_steps=1, device=env.device)
    actor, qvalue = actor.to(env.device), qvalue.to(env.device)
    return Agent(actor, TensorDictSequential(actor, noise), qvalue)


def make_loss_module(agent: Agent, env: DesignEnv, cfg: DictConfig) -> tuple[LossModule, SoftUpdate]:
    """TD3Loss (twin delayed critics, target smoothing) or DDPGLoss, and the soft target update."""
    a = cfg.agent
    if a.name == "td3":
        loss: LossModule = TD3Loss(agent.actor, agent.qvalue, action_spec=env.action_spec_unbatched,
                                   num_qvalue_nets=2, policy_noise=float(a.policy_noise),
                                   noise_clip=float(a.noise_clip), loss_function="l2",
                                   delay_actor=True, delay_qvalue=True)
    else:
        loss = DDPGLoss(agent.actor, agent.qvalue, loss_function="l2", delay_actor=True, delay_value=True)
    loss.make_value_estimator(gamma=float(a.gamma))
    return loss, SoftUpdate(loss, tau=float(a.tau))


def make_collector(env: DesignEnv, agent: Agent, cfg: DictConfig, total_frames: int,
                   init_random_frames: int) -> Collector:
    """Steps the batched env with the exploration policy; random actions for the first frames."""
    t = cfg.train
    return Collector(env, agent.explore, frames_per_batch=int(t.frames_per_batch), total_frames=total_frames,
                     init_random_frames=init_random_frames, device=env.device)


def make_replay_buffer(cfg: DictConfig, device: str | torch.device) -> TensorDictReplayBuffer:
    return TensorDictReplayBuffer(storage=LazyTensorStorage(int(cfg.agent.buffer_size), device=device),
                                  batch_size=int(cfg.agent.batch_size))


def make_optimizers(loss: LossModule, cfg: DictConfig) -> tuple[torch.optim.Optimizer, torch.optim.Optimizer]:
    """Adam for the actor and for the critic(s) (Table 1: 3e-4 each)."""
    actor_params = list(loss.actor_network_params.flatten_keys().values())
    critic = loss.qvalue_network_params if hasattr(loss, "qvalue_network_params") else loss.value_network_params
    critic_params = list(critic.flatten_keys().values())
    return (torch.optim.Adam(actor_params, lr=float(cfg.agent.lr_actor)),
            torch.optim.Adam(critic_params, lr=float(cfg.agent.lr_critic)))
