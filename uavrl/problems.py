"""The paper's optimisation problems P1-P4 as objectives over evaluated designs (eq. 20-23).

An objective is what the problem minimises, in physical units; the reward is its negative times
``reward_scale``. Every problem runs with either curve; the paper's pairs are P1-spiral,
P2-oval, P3a-spiral, P3b-oval and P4-spiral.

Energy is reported as the average power in W (the paper's tables do the same: E = P tau).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import torch
from torch import Tensor

from uavrl.errors import ConfigError, check_range
from uavrl.physics import Evaluation


@dataclass(frozen=True)
class Problem:
    """One optimisation problem; ``kind`` is ``energy``, ``outage`` or ``energy_outage``."""

    name: str
    kind: str
    paper_curve: str
    t_th: float = 1.0  # s: P4's cap on every point's T_max
    lambda_c: float = 1.0  # W per grid point over the cap (eq. 23)
    reward_scale: float = 0.01

    KINDS: ClassVar[tuple[str, ...]] = ("energy", "outage", "energy_outage")

    def __post_init__(self) -> None:
        check_range("problem.t_th", self.t_th, low=0.0)
        check_range("problem.lambda_c", self.lambda_c, low=0.0)
        check_range("problem.reward_scale", self.reward_scale, low=0.0, low_open=True)
        if self.kind not in self.KINDS:
            raise ConfigError(f"problem.kind={self.kind!r} is not a known option: allowed {', '.join(self.KINDS)}")

    @property
    def unit(self) -> str:
        return "s" if self.kind == "outage" else "W"

    def violations(self, ev: Evaluation) -> Tensor:
        """Number of grid points with T_max > T_th, (B,)."""
        return (ev.cov.tmax > self.t_th + 1e-9).sum(-1).to(torch.float64)

    def objective(self, ev: Evaluation) -> Tensor:
        """What the problem minimises for each design, (B,): W, s, or W + lambda_c * violations."""
        if self.kind == "energy":
            return ev.avg_power_w
        if self.kind == "outage":
            return ev.cov.tmax_worst
        return ev.avg_power_w + self.lambda_c * self.violations(ev)

    def feasible(self, ev: Evaluation) -> Tensor:
        """Whether each design meets the problem's constraint (only P4 has one), (B,)."""
        if self.kind != "energy_outage":
            return torch.ones(len(ev), dtype=torch.bool)
        return ev.cov.tmax_worst <= self.t_th + 1e-9

    REWARD_FLOOR: ClassVar[float] = -1e6

    def reward(self, objective: Tensor) -> Tensor:
        """Eq. (20)-(22): minus the objective, scaled; floored at -1e6 so an infinite power
        (a UAV at rest) still gives the critic a finite target."""
        r = -self.reward_scale * objective
        return torch.nan_to_num(r, nan=self.REWARD_FLOOR, neginf=self.REWARD_FLOOR).clamp(min=self.REWARD_FLOOR)


PROBLEMS: dict[str, tuple[str, str]] = {
    "P1": ("energy", "spiral"),
    "P2": ("energy", "oval"),
    "P3a": ("outage", "spiral"),
    "P3b": ("outage", "oval"),
    "P4": ("energy_outage", "spiral"),
}
"""Registry: problem name -> (kind, the curve the paper pairs it with)."""


def make_problem(name: str, **options: float) -> Problem:
    """Build a problem by registry name (``P1`` ... ``P4``) with its options."""
    if name not in PROBLEMS:
        raise ConfigError(f"problem={name!r} is not a known option: allowed {', '.join(PROBLEMS)}")
    kind, curve = PROBLEMS[name]
    return Problem(name, kind, curve, **options)
