"""The contextual design environment: every row of the batch its own scenario, one step per episode.

Reset draws a context per row (:class:`~uavrl.amortize.context.ContextSettings`, or the fixed list of a
validation set); the observation is the context's :func:`~uavrl.amortize.context.features` (zeros for the
context-blind ablation). The action is the searched design parameters normalised to [-1, 1] over the
context's box (:class:`~uavrl.amortize.space.ContextSpace`): the policy answers the question in one
forward pass. The step evaluates each row's design in its own scenario at the training resolution
(``env.grid_n``, ``env.dt``) and rewards it by P4 with the row's cap (eq. 22-23, infeasible designs
penalised per grid point over the cap, as for one problem; by default on a log scale,
:func:`context_reward`); the episode then terminates, so a critic's
target is the reward itself (a contextual bandit, TorchRL's ``terminated``). The context, the design and
its scores are part of the observation, so the run tracks every evaluation from the collected data.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from uavrl.amortize.context import KEYS, features
from uavrl.amortize.space import ContextSpace
from uavrl.configuration.experiment import Physics
from uavrl.physics import CoverageSpec, evaluate_designs
from uavrl.problems import Problem, Scores
from uavrl.problems.base import REWARD_FLOOR

FEATURE_DIM = 7
SCORE_KEYS = ("objective", "avg_power_w", "tmax_worst_s", "flight_outside_s", "violations")


REWARDS = ("log", "problem")
"""``reward``: ``log`` (default), -ln(reward objective / level-flight floor); ``problem``, the problem's own."""


def context_reward(problem: Problem, scores: Scores, kind: str, floor_w: float) -> torch.Tensor:
    """The reward of scored designs (M,): the problem's (eq. 22-23: minus the power plus lambda_c W per grid
    point over the cap, scaled) for ``problem``, or ``log``: -ln of that same reward objective over the
    level-flight floor ``floor_w`` (W). The log is monotone, so it ranks designs exactly as the problem does,
    but a 2 % power gap reads 0.02 in every context while a design at 49 kW (a short period in a wide cell)
    reads -6 instead of -490: the critic's squared error is not spent on the far designs."""
    if kind == "problem":
        return problem.reward(scores)
    ratio = problem.reward_objective(scores) / floor_w
    r = -torch.log(torch.nan_to_num(ratio, nan=math.inf).clamp(min=1e-12))
    return torch.nan_to_num(r, neginf=-math.log(-REWARD_FLOOR)).clamp(min=-math.log(-REWARD_FLOOR))


def problem_of(base: Problem, cap_s: float) -> Problem:
    """P4 with the cap ``cap_s`` (s) of a context, the rest (lambda_c, reward scale) as configured."""
    return type(base)(dataclasses.replace(base.config, t_th=float(cap_s)))


def score_context(
    space: ContextSpace,
    base: Problem,
    spec: CoverageSpec,
    ctx: torch.Tensor,
    params: torch.Tensor,
    phys: Physics | None = None,
) -> Scores:
    """Scores (each (M,)) of designs ``params`` (M, D) in the context ``ctx`` (5,) at resolution ``spec``."""
    phys = phys or space.physics(ctx)
    ev = evaluate_designs(phys.curve, params, phys.energy, spec, phys.device, phys.flight)
    return problem_of(base, float(ctx[KEYS.index("t_th")])).score(ev)


class ContextEnv(EnvBase):
    """B contexts at once (``batch_size=[B]``), each answered by one action (module docstring)."""

    batch_locked = True

    def __init__(
        self,
        space: ContextSpace,
        problem: Problem,
        spec: CoverageSpec,
        batch: int,
        seed: int = 0,
        fixed: torch.Tensor | None = None,
        blind: bool = False,
        reward: str = "log",
    ) -> None:
        super().__init__(device="cpu", batch_size=torch.Size((batch,)))
        self.space, self.problem, self.spec, self.blind, self.reward_kind = space, problem, spec, blind, reward
        self.floor_w = float(space.base.scenario.level_flight_min_power)  # the airframe's: the same in every context
        self.fixed = None if fixed is None else fixed.to(torch.float64).reshape(-1, len(KEYS))
        if self.fixed is not None and self.fixed.shape[0] != batch:
            raise ValueError(f"{self.fixed.shape[0]} fixed contexts for a batch of {batch}")
        self.gamma0_db = float(space.base.scenario.gamma0_db)
        self.evaluations = 0
        self._cache: dict[tuple[float, ...], Physics] = {}
        bs, s, d = self.batch_size, space.dim, space.base.curve.dim
        f64 = torch.float64
        scores = {k: Unbounded(shape=(*bs, 1), dtype=f64) for k in SCORE_KEYS}
        self.observation_spec = Composite(
            observation=Bounded(-1.0, 1.0, shape=(*bs, FEATURE_DIM), dtype=torch.float32),
            context=Unbounded(shape=(*bs, len(KEYS)), dtype=f64),
            params=Unbounded(shape=(*bs, d), dtype=f64),
            feasible=Categorical(2, shape=(*bs, 1), dtype=torch.bool),
            **scores,
            shape=bs,
        )
        self.action_spec = Bounded(-1.0, 1.0, shape=(*bs, s), dtype=torch.float32)
        self.reward_spec = Unbounded(shape=(*bs, 1), dtype=torch.float32)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*bs, 1), dtype=torch.bool),
            terminated=Categorical(2, shape=(*bs, 1), dtype=torch.bool),
            truncated=Categorical(2, shape=(*bs, 1), dtype=torch.bool),
            shape=bs,
        )
        self._ctx = torch.zeros((*bs, len(KEYS)), dtype=f64)
        self.set_seed(seed)

    def _set_seed(self, seed: int | None) -> None:
        self.rng = torch.Generator().manual_seed(0 if seed is None else int(seed))

    def physics(self, ctx: torch.Tensor) -> Physics:
        """The physics of a context, kept for a validation set's fixed contexts."""
        if self.fixed is None:
            return self.space.physics(ctx)
        key = tuple(float(v) for v in ctx)
        if key not in self._cache:
            self._cache[key] = self.space.physics(ctx)
        return self._cache[key]

    def observe(self, ctx: torch.Tensor) -> torch.Tensor:
        """The policy's observation of contexts (..., 5): their features, or zeros for the blind ablation."""
        z = features(ctx, self.space.dist, self.gamma0_db)
        return torch.zeros_like(z) if self.blind else z

    def _blank(self, rows: int) -> dict[str, torch.Tensor]:
        out = {k: torch.zeros(rows, 1, dtype=torch.float64) for k in SCORE_KEYS}
        out["feasible"] = torch.zeros(rows, 1, dtype=torch.bool)
        out["params"] = torch.zeros(rows, self.space.base.curve.dim, dtype=torch.float64)
        return out

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        n = self.batch_size[0]
        mask = torch.ones(n, dtype=torch.bool)
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(n)
        fresh = self.fixed[mask] if self.fixed is not None else self.space.dist.sample(int(mask.sum()), self.rng)
        self._ctx = self._ctx.clone()
        self._ctx[mask] = fresh
        false = torch.zeros(n, 1, dtype=torch.bool)
        return TensorDict(
            {
                "observation": self.observe(self._ctx),
                "context": self._ctx.clone(),
                **self._blank(n),
                "done": false,
                "terminated": false.clone(),
                "truncated": false.clone(),
            },
            batch_size=[n],
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        n = self.batch_size[0]
        action = tensordict.get("action").to(torch.float64)
        out = self._blank(n)
        rewards = torch.zeros(n, 1, dtype=torch.float32)
        for i in range(n):
            ctx = self._ctx[i]
            phys = self.physics(ctx)
            params = self.space.design(phys, action[i])
            scores = score_context(self.space, self.problem, self.spec, ctx, params, phys)
            problem = problem_of(self.problem, float(ctx[KEYS.index("t_th")]))
            rewards[i, 0] = float(context_reward(problem, scores, self.reward_kind, self.floor_w)[0])
            out["params"][i] = params[0]
            out["feasible"][i, 0] = bool(scores["feasible"][0])
            for k in SCORE_KEYS:
                out[k][i, 0] = float(scores[k][0])
        self.evaluations += n
        true = torch.ones(n, 1, dtype=torch.bool)
        return TensorDict(
            {
                "observation": self.observe(self._ctx),
                "context": self._ctx.clone(),
                **out,
                "reward": rewards,
                "done": true,
                "terminated": true.clone(),
                "truncated": torch.zeros(n, 1, dtype=torch.bool),
            },
            batch_size=[n],
        )
