"""One full evaluation of designs: average power (W) plus the P_c and T_max maps.

This is the function the CLI (``uavrl.evaluate``), the environment and the search all call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor

from uavrl.errors import check_range
from uavrl.physics.coverage import CoverageResult, CoverageSpec, coverage
from uavrl.physics.energy import average_power, resolve_method
from uavrl.physics.trajectories import Curve


@dataclass(frozen=True)
class EnergySpec:
    """``method``: see :mod:`uavrl.physics.energy` (``default`` = the curve's physical method); ``dt`` in s."""

    method: str = "default"
    dt: float = 1.0

    def __post_init__(self) -> None:
        check_range("energy.dt", self.dt, low=0.0, low_open=True)


@dataclass
class Evaluation:
    """Results for B designs."""

    curve: Curve
    params: Tensor  # (B, 2)
    energy: EnergySpec
    spec: CoverageSpec
    avg_power_w: Tensor  # (B,)
    cov: CoverageResult

    def __len__(self) -> int:
        return self.params.shape[0]

    def conventions(self) -> dict[str, Any]:
        """Every modelling choice that produced these numbers."""
        return {
            "curve": self.curve.name,
            **self.curve.describe(),
            "energy_method": resolve_method(self.curve.name, self.energy.method),
            "energy_dt_s": self.energy.dt,
            "coverage_window": self.spec.window,
            "coverage_dt_s": self.spec.dt,
            "grid_n": self.spec.grid_n,
            "hole_threshold": self.spec.hole_threshold,
        }

    def summary(self, i: int) -> dict[str, Any]:
        """The JSON-ready summary of design ``i``."""
        s = self.curve.scenario
        names = self.curve.param_names
        return {
            **{n: float(self.params[i, j]) for j, n in enumerate(names)},
            "avg_power_w": float(self.avg_power_w[i]),
            "tmax_worst_s": float(self.cov.tmax_worst[i]),
            "coverage_min": float(self.cov.coverage_min[i]),
            "coverage_mean": float(self.cov.coverage_mean[i]),
            "hole_fraction": float(self.cov.hole_fraction[i]),
            "coverage_radius_m": s.coverage_radius,
            "grid_points": int(self.cov.points.shape[0]),
            "level_flight_min_power_w": s.level_flight_min_power,
            "conventions": self.conventions(),
        }


def evaluate_designs(
    curve: Curve,
    params: Tensor,
    energy: EnergySpec = EnergySpec(),
    spec: CoverageSpec = CoverageSpec(),
    device: str | torch.device = "cpu",
) -> Evaluation:
    """Average power and coverage maps for each row of ``params`` (B, 2) in one batched pass."""
    params = torch.as_tensor(params, dtype=torch.float64).reshape(-1, 2)
    curve.check_params(params)
    power = average_power(curve, params.to(device), energy.method, energy.dt).cpu()
    cov = coverage(curve, params, spec, device)
    return Evaluation(curve, params, energy, spec, power, cov)
