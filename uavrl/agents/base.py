"""What an agent is: networks, an exploration module, a loss module and named parameter groups.

An agent is one :class:`Algorithm` subclass (registered with :func:`register_algorithm`) plus one
YAML in ``conf/agent/``, in the manner of BenchMARL's algorithm registry. It supplies

* its greedy policy (``actor``) and exploration policy (``exploration``), built on the
  environment's specs (:meth:`Algorithm.make_networks`, :meth:`Algorithm.make_exploration`);
* its TorchRL loss module (:meth:`Algorithm.make_loss`) and target-network updater;
* its parameter groups (:meth:`Algorithm.groups`): each names its parameters, learning rate, how
  often it is updated and the loss that updates it.

The generic update step (:class:`uavrl.agents.update.Updater`) steps every group whose turn it is,
value losses first, as TorchRL's ``sota-implementations/td3`` does.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from uavrl.core.errors import ConfigError
from uavrl.core.registry import Registry
from uavrl.core.settings import Settings, setting


@dataclass(frozen=True)
class AgentConfig(Settings):
    """``agent.*`` shared by the actor-critic agents (Table 1 defaults)."""

    section = "agent"

    name: str = setting("td3", doc="which agent: a key of uavrl.agents.ALGORITHMS")
    hidden: tuple[int, ...] = setting(default_factory=lambda: (256, 256), doc="hidden layer sizes of every network")
    lr_actor: float = setting(3e-4, doc="actor learning rate (Adam)", gt=0.0, le=1.0)
    lr_critic: float = setting(3e-4, doc="critic learning rate (Adam)", gt=0.0, le=1.0)
    batch_size: int = setting(256, doc="transitions per gradient step", ge=1, le=1_000_000, integer=True)
    buffer_size: int = setting(
        1_000_000, doc="replay buffer capacity (transitions)", ge=1, le=100_000_000, integer=True
    )
    tau: float = setting(0.005, doc="soft target update (Table 1's target network update period)", gt=0.0, le=1.0)
    gamma: float = setting(0.99, doc="discount factor", ge=0.0, le=1.0)

    def check(self) -> None:
        hidden = self.hidden
        if isinstance(hidden, (str, bytes)) or not hasattr(hidden, "__iter__"):
            raise ConfigError(f"agent.hidden={hidden!r}: allowed a list of layer sizes, e.g. [256, 256]")
        sizes = tuple(hidden)
        if not sizes or any(not isinstance(h, int) or isinstance(h, bool) or not 1 <= h <= 65_536 for h in sizes):
            raise ConfigError(f"agent.hidden={list(sizes)}: allowed a non-empty list of integers in [1, 65536]")
        object.__setattr__(self, "hidden", sizes)


@dataclass(frozen=True)
class NoisyAgentConfig(AgentConfig):
    """An agent that explores with Gaussian noise on a deterministic actor (TD3, DDPG)."""

    sigma: float = setting(0.1, doc="exploration noise std at the start (normalised action units)", ge=0.0)
    sigma_end: float = setting(0.1, doc="exploration noise std after sigma_anneal_frames", ge=0.0)
    sigma_anneal_frames: int = setting(
        1, doc="frames over which the noise std goes from sigma to sigma_end", ge=1, integer=True
    )


@dataclass
class ParamGroup:
    """Parameters updated together by one optimiser (Adam at ``lr``) on every ``every``-th update,
    from ``loss(batch)``; ``after`` runs after its step (a target-network update, say)."""

    name: str
    params: list[Any]
    lr: float
    every: int
    loss: Callable[[Any], Any]
    after: Callable[[], None] | None = None


class Algorithm(ABC):
    """One agent, built for one environment (see the module docstring)."""

    name: ClassVar[str]
    Config: ClassVar[type[AgentConfig]] = NoisyAgentConfig

    def __init__(self, config: AgentConfig, env: Any) -> None:
        import torch

        self.config = config
        self.device = env.device
        self.actor, self.critic = self.make_networks(env)
        with torch.no_grad():  # lazy layers take their shapes from a fake step
            td = env.fake_tensordict()
            self.actor(td)
            self.critic(td)
        self.exploration, self.noise = self.make_exploration(env)
        self.loss = self.make_loss(env)
        self.loss.make_value_estimator(gamma=float(config.gamma))
        self.target_updater = self.make_target_updater()

    # ---- pieces (override any) ---------------------------------------------------------------
    def make_networks(self, env: Any) -> tuple[Any, Any]:
        """Actor MLP -> TanhModule onto the action box; critic ValueOperator(MLP) of (observation, action)."""
        from tensordict.nn import TensorDictModule, TensorDictSequential
        from torch import nn
        from torchrl.modules import MLP, TanhModule, ValueOperator

        spec = env.action_spec_unbatched
        hidden = list(self.config.hidden)
        actor = TensorDictSequential(
            TensorDictModule(
                MLP(out_features=spec.shape[-1], num_cells=hidden, activation_class=nn.ReLU),
                in_keys=["observation"],
                out_keys=["param"],
            ),
            TanhModule(in_keys=["param"], out_keys=["action"], spec=spec),
        ).to(env.device)
        critic = ValueOperator(
            MLP(out_features=1, num_cells=hidden, activation_class=nn.ReLU), in_keys=["observation", "action"]
        ).to(env.device)
        return actor, critic

    def make_exploration(self, env: Any) -> tuple[Any, Any]:
        """Gaussian noise on the actor's action, annealed from ``sigma`` to ``sigma_end`` (a
        :class:`NoisyAgentConfig`); an agent that explores otherwise returns ``(policy, None)``."""
        from tensordict.nn import TensorDictSequential
        from torchrl.modules import AdditiveGaussianModule

        c = self.config
        noise = AdditiveGaussianModule(
            spec=env.action_spec_unbatched,
            sigma_init=float(c.sigma),
            sigma_end=float(c.sigma_end),
            annealing_num_steps=int(c.sigma_anneal_frames),
            device=env.device,
        )
        return TensorDictSequential(self.actor, noise), noise

    @abstractmethod
    def make_loss(self, env: Any) -> Any:
        """The TorchRL loss module."""

    def make_target_updater(self) -> Any:
        from torchrl.objectives import SoftUpdate

        return SoftUpdate(self.loss, tau=float(self.config.tau))

    @abstractmethod
    def groups(self) -> list[ParamGroup]:
        """The parameter groups, value losses first."""

    # ---- during training ---------------------------------------------------------------------
    def anneal(self, frames: int) -> None:
        """Advance the exploration schedule by ``frames`` collected frames."""
        if self.noise is not None:
            self.noise.step(frames)

    def exploration_sigma(self) -> float | None:
        """The exploration noise's current std (None without Gaussian noise)."""
        sigma = getattr(self.noise, "sigma", None)
        return None if sigma is None else float(sigma)

    def state_dict(self) -> dict[str, Any]:
        """Everything learned or scheduled (networks, targets, exploration schedule)."""
        out = {"loss": self.loss.state_dict()}
        if self.noise is not None:
            out["noise"] = self.noise.state_dict()
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.loss.load_state_dict(state["loss"])
        if self.noise is not None and "noise" in state:
            self.noise.load_state_dict(state["noise"])


ALGORITHMS: Registry[type[Algorithm]] = Registry("agent")
"""Agent class by ``agent.name``. Built-in: ``td3``, ``ddpg``."""

A = TypeVar("A", bound=type[Algorithm])


def register_algorithm(cls: A) -> A:
    """Class decorator: make an :class:`Algorithm` subclass selectable as ``agent=<cls.name>``."""
    return ALGORITHMS.register(cls)


def make_algorithm(config: AgentConfig, env: Any) -> Algorithm:
    return ALGORITHMS.choose(config.name, "agent.name")(config, env)
