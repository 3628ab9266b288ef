"""A TorchRL environment whose state is a batch of trajectory designs (the paper's MDP, Sec. IV.A).

State: the design's parameters, normalised to [-1, 1] over the configured box (spiral (k, zeta),
oval (a, b)). Action: a 2-vector in [-1, 1] of normalised parameter changes; one unit moves a
parameter by ``step`` times half its box. Parameters are clipped to the box (and a <= b for
ovals). Reward: the problem's (eq. 20-23), from one batched physics evaluation of all B designs at
the training resolution. Episodes last ``n_steps`` and end by truncation, never termination.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from uavrl.errors import ConfigError, check_choice, check_range
from uavrl.physics import CoverageSpec, Curve, EnergySpec, evaluate_designs
from uavrl.problems import Problem


class DesignEnv(EnvBase):
    """B designs stepped at once (``batch_size=[B]``, or ``[]`` for one)."""

    batch_locked = True

    def __init__(
        self,
        curve: Curve,
        problem: Problem,
        box: torch.Tensor,
        energy: EnergySpec,
        coverage: CoverageSpec,
        n_steps: int = 20,
        step: float = 0.1,
        start: str = "random",
        start_params: torch.Tensor | None = None,
        batch_size: tuple[int, ...] | torch.Size = (),
        device: str | torch.device = "cpu",
        seed: int = 0,
    ) -> None:
        super().__init__(device=device, batch_size=torch.Size(batch_size))
        self.curve, self.problem, self.energy, self.coverage = curve, problem, energy, coverage
        self.box = torch.as_tensor(box, dtype=torch.float64).reshape(2, 2)  # rows: low, high
        if not bool((self.box[1] > self.box[0]).all()):
            raise ConfigError(f"curve.box={self.box.tolist()}: each high must exceed its low")
        curve.check_params(self.box, where="curve.box {row}: ")
        self.n_steps = int(check_range("env.n_steps", n_steps, low=1, integer=True))
        self.step_size = check_range("env.step", step, low=0.0, low_open=True, high=2.0)
        self.start = check_choice("env.start", start, ("random", "fixed"))
        self.start_params = None if start_params is None else torch.as_tensor(start_params, dtype=torch.float64).reshape(2)
        self.evaluations = 0  # objective evaluations done (one per design per step)
        bs = self.batch_size
        f32 = torch.float32
        self.observation_spec = Composite(
            observation=Bounded(-1.0, 1.0, shape=(*bs, 2), dtype=f32, device=self.device),
            objective=Unbounded(shape=(*bs, 1), dtype=torch.float64, device=self.device),
            avg_power_w=Unbounded(shape=(*bs, 1), dtype=torch.float64, device=self.device),
            tmax_worst_s=Unbounded(shape=(*bs, 1), dtype=torch.float64, device=self.device),
            params=Unbounded(shape=(*bs, 2), dtype=torch.float64, device=self.device),
            shape=bs,
            device=self.device,
        )
        self.action_spec = Bounded(-1.0, 1.0, shape=(*bs, 2), dtype=f32, device=self.device)
        self.reward_spec = Unbounded(shape=(*bs, 1), dtype=f32, device=self.device)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=self.device),
            terminated=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=self.device),
            truncated=Categorical(2, shape=(*bs, 1), dtype=torch.bool, device=self.device),
            shape=bs,
            device=self.device,
        )
        self._params = torch.zeros((*bs, 2), dtype=torch.float64, device=self.device)
        self._count = torch.zeros((*bs, 1), dtype=torch.int64, device=self.device)
        self._objective = torch.zeros((*bs, 3), dtype=torch.float64, device=self.device)  # objective, W, s
        self.set_seed(seed)

    # ---- parameter space -------------------------------------------------------------------
    def normalise(self, params: torch.Tensor) -> torch.Tensor:
        lo, hi = self.box.to(params.device)
        return (2.0 * (params - lo) / (hi - lo) - 1.0).to(torch.float32)

    def _project(self, params: torch.Tensor) -> torch.Tensor:
        lo, hi = self.box.to(params.device)
        params = torch.maximum(torch.minimum(params, hi), lo)
        if self.curve.name == "oval":  # keep a <= b
            params = torch.stack((torch.minimum(params[..., 0], params[..., 1]), params[..., 1]), -1)
        return params

    def _evaluate(self, params: torch.Tensor) -> torch.Tensor:
        """(..., 3): the problem's objective, the average power (W) and the worst T_max (s)."""
        flat = params.reshape(-1, 2)
        ev = evaluate_designs(self.curve, flat, self.energy, self.coverage, self.device)
        self.evaluations += flat.shape[0]
        out = torch.stack((self.problem.objective(ev), ev.avg_power_w, ev.cov.tmax_worst), -1)
        return out.reshape(*params.shape[:-1], 3).to(self.device)

    def _outputs(self) -> dict[str, torch.Tensor]:
        o = self._objective
        return {"observation": self.normalise(self._params), "params": self._params.clone(),
                "objective": o[..., :1].clone(), "avg_power_w": o[..., 1:2].clone(), "tmax_worst_s": o[..., 2:3].clone()}

    # ---- EnvBase ---------------------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        self.rng = torch.Generator().manual_seed(0 if seed is None else int(seed))

    def _starts(self, n: int) -> torch.Tensor:
        if self.start == "fixed" and self.start_params is not None:
            return self._project(self.start_params.expand(n, 2).clone())
        lo, hi = self.box
        p = lo + (hi - lo) * torch.rand(n, 2, generator=self.rng, dtype=torch.float64)
        return self._project(p)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        bs = self.batch_size
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(*bs, 1)[..., 0] if bs else tensordict.get("_reset").reshape(())
        fresh = self._starts(max(1, bs.numel())).to(self.device).reshape(*bs, 2)
        if mask is None:
            self._params, self._count = fresh, torch.zeros_like(self._count)
            self._objective = self._evaluate(self._params)
        elif bool(mask.any()):
            self._params = torch.where(mask[..., None], fresh, self._params)
            self._count = torch.where(mask[..., None], torch.zeros_like(self._count), self._count)
            self._objective = torch.where(mask[..., None], self._evaluate(self._params), self._objective)
        false = torch.zeros((*bs, 1), dtype=torch.bool, device=self.device)
        return TensorDict({**self._outputs(), "done": false, "terminated": false.clone(), "truncated": false.clone()},
                          batch_size=bs, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").to(torch.float64).clamp(-1.0, 1.0)
        lo, hi = self.box.to(self.device)
        self._params = self._project(self._params + action * self.step_size * (hi - lo) / 2.0)
        self._objective = self._evaluate(self._params)
        self._count = self._count + 1
        truncated = self._count >= self.n_steps
        return TensorDict(
            {**self._outputs(), "reward": self.problem.reward(self._objective[..., :1]).to(torch.float32),
             "done": truncated.clone(), "terminated": torch.zeros_like(truncated), "truncated": truncated},
            batch_size=self.batch_size, device=self.device,
        )
