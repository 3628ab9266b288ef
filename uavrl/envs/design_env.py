"""A TorchRL environment whose state is a batch of trajectory designs (the paper's MDP, Sec. IV.A).

State: the S searched parameters of the design (``curve.search``; the family's own by default),
normalised to [-1, 1] over ``curve.box``; ``params`` holds the whole design (D, ``tau`` included).
Action: S normalised parameter changes in [-1, 1]; one unit moves a parameter by ``env.step`` times
half its box; the unsearched parameters never move. Designs are clamped to the box and projected
onto the family's feasible set (a <= b for ovals). Reward: the
problem's (eq. 20-23), from one batched evaluation of all B designs through the shared
:class:`~uavrl.solvers.objective.Objective` at the training resolution. Every evaluated design's scores
(``objective``, ``feasible``, ``avg_power_w``, ``tmax_worst_s``, ...) are part of the observation,
so solvers count and track evaluations from the collected data alone.

The environment never ends an episode itself: :func:`make_env` adds TorchRL's ``StepCounter``
(truncation after ``env.n_steps``) and ``RewardSum``, and runs ``env.num_workers`` copies in a
``ParallelEnv`` when asked. A reset evaluates only the rows it resets.
"""

from __future__ import annotations

import dataclasses
import os
from functools import partial

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import (
    Compose,
    EnvBase,
    EnvCreator,
    ParallelEnv,
    RewardSum,
    StepCounter,
    TransformedEnv,
)

from uavrl.core.errors import check_choice
from uavrl.solvers.objective import Objective


class DesignEnv(EnvBase):
    """B designs stepped at once (``batch_size=[B]``, or ``[]`` for one)."""

    batch_locked = True

    def __init__(
        self,
        objective: Objective,
        step: float = 0.1,
        start: str = "random",
        start_params: torch.Tensor | None = None,
        batch_size: tuple[int, ...] | torch.Size = (),
        device: str | torch.device = "cpu",
        seed: int = 0,
    ) -> None:
        super().__init__(device=device, batch_size=torch.Size(batch_size))
        self.objective = objective
        self.space = objective.phys.space
        self.box = self.space.box.to(torch.float64)  # (2, S): rows low, high of the searched parameters
        self.dim = self.space.dim  # S: observation and action
        self.full_dim = objective.phys.curve.dim  # D: the designs (``params``)
        self.step_size = float(step)
        self.start = check_choice("env.start", start, ("random", "fixed"))
        self.start_params = (
            None if start_params is None else objective.phys.curve.complete(start_params).reshape(self.full_dim)
        )
        self.score_keys = ("feasible", *objective.problem.score_keys)
        self.evaluations = 0  # designs evaluated by this process (for tests; training counts from the data)
        bs, d, dev = self.batch_size, self.dim, self.device
        f64 = torch.float64
        scores = {
            k: (
                Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=dev)
                if k == "feasible"
                else Unbounded(shape=(*bs, 1), dtype=f64, device=dev)
            )
            for k in self.score_keys
        }
        self.observation_spec = Composite(
            observation=Bounded(-1.0, 1.0, shape=(*bs, d), dtype=torch.float32, device=dev),
            params=Unbounded(shape=(*bs, self.full_dim), dtype=f64, device=dev),
            **scores,
            shape=bs,
            device=dev,
        )
        self.action_spec = Bounded(-1.0, 1.0, shape=(*bs, d), dtype=torch.float32, device=dev)
        self.reward_spec = Unbounded(shape=(*bs, 1), dtype=torch.float32, device=dev)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=dev),
            terminated=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=dev),
            truncated=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=dev),
            shape=bs,
            device=dev,
        )
        self._params = torch.zeros((*bs, self.full_dim), dtype=f64, device=dev)
        self._scores = {
            k: torch.zeros((*bs, 1), dtype=torch.bool if k == "feasible" else f64, device=dev) for k in self.score_keys
        }
        self.set_seed(seed)

    # ---- parameter space -------------------------------------------------------------------
    def normalise(self, params: torch.Tensor) -> torch.Tensor:
        """The searched parameters of designs (..., D) in [-1, 1] over their box, (..., S)."""
        lo, hi = self.box.to(params.device)
        searched = params[..., list(self.space.index)]
        return (2.0 * (searched - lo) / (hi - lo) - 1.0).to(torch.float32)

    def _evaluate(self, params: torch.Tensor) -> dict[str, torch.Tensor]:
        """Scores (..., 1) of designs (..., D)."""
        flat = params.reshape(-1, self.full_dim)
        scores = self.objective(flat)
        self.evaluations += flat.shape[0]
        return {k: scores[k].reshape(*params.shape[:-1], 1).to(self.device) for k in self.score_keys}

    def _outputs(self) -> dict[str, torch.Tensor]:
        return {
            "observation": self.normalise(self._params),
            "params": self._params.clone(),
            **{k: v.clone() for k, v in self._scores.items()},
        }

    # ---- EnvBase ---------------------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        self.rng = torch.Generator().manual_seed(0 if seed is None else int(seed))

    def _starts(self, n: int) -> torch.Tensor:
        if self.start == "fixed" and self.start_params is not None:
            return self.objective.project(self.start_params.expand(n, self.full_dim).clone())
        lo, hi = self.box
        x = lo + (hi - lo) * torch.rand(n, self.dim, generator=self.rng, dtype=torch.float64)
        return self.objective.project(self.space.expand(x))

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: object) -> TensorDictBase:
        bs = self.batch_size
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(*bs)
        else:
            mask = torch.ones(bs, dtype=torch.bool, device=self.device)
        rows = int(mask.sum())
        if rows:
            fresh = self._starts(rows).to(self.device)
            scores = self._evaluate(fresh)  # only the rows being reset are evaluated
            self._params = self._params.clone()
            self._params[mask] = fresh
            for k in self.score_keys:
                self._scores[k] = self._scores[k].clone()
                self._scores[k][mask] = scores[k]
        false = torch.zeros((*bs, 1), dtype=torch.bool, device=self.device)
        return TensorDict(
            {**self._outputs(), "done": false, "terminated": false.clone(), "truncated": false.clone()},
            batch_size=bs,
            device=self.device,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").to(torch.float64).clamp(-1.0, 1.0)
        lo, hi = self.box.to(self.device)
        moved = self._params.clone()
        idx = list(self.space.index)
        moved[..., idx] = moved[..., idx] + action * self.step_size * (hi - lo) / 2.0
        self._params = self.objective.project(moved.reshape(-1, self.full_dim)).reshape(moved.shape)
        self._scores = self._evaluate(self._params)
        reward = self.objective.problem.reward({k: v[..., 0] for k, v in self._scores.items()})[..., None]
        false = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        return TensorDict(
            {
                **self._outputs(),
                "reward": reward.to(torch.float32),
                "done": false,
                "terminated": false.clone(),
                "truncated": false.clone(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )


def make_env(
    objective: Objective,
    n_steps: int,
    step: float = 0.1,
    start: str = "random",
    start_params: torch.Tensor | None = None,
    batch: int = 1,
    seed: int = 0,
    num_workers: int = 1,
) -> TransformedEnv:
    """The training environment: ``num_workers`` x (batch / num_workers) designs, with TorchRL's
    ``StepCounter(max_steps=n_steps)`` and ``RewardSum``.

    With several workers each gets an equal share of the cores for its torch ops and its coverage
    kernel (``coverage.threads=0``), so the workers do not oversubscribe the machine."""
    device = objective.phys.device
    if num_workers == 1:
        base: EnvBase = DesignEnv(objective, step, start, start_params, batch_size=(batch,), device=device, seed=seed)
    else:
        threads = max(1, (os.cpu_count() or 1) // num_workers)
        if objective.spec.threads == 0:
            objective = dataclasses.replace(objective, spec=dataclasses.replace(objective.spec, threads=threads))
        makers = [
            EnvCreator(
                partial(
                    DesignEnv,
                    objective,
                    step,
                    start,
                    start_params,
                    batch_size=(batch // num_workers,),
                    device=device,
                    seed=seed + 1000 * i,
                )
            )
            for i in range(num_workers)
        ]
        base = ParallelEnv(num_workers, makers, device=device, num_sub_threads=threads, mp_start_method="spawn")
    return TransformedEnv(base, Compose(StepCounter(max_steps=n_steps), RewardSum()))
