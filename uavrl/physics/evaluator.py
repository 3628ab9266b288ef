"""One full evaluation of designs: average power (W) plus the P_c and T_max maps.

This is the function the CLI (``uavrl.evaluate``), the environment and the search all call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor

from uavrl.errors import ConfigError
from uavrl.physics.coverage import CoverageResult, CoverageSpec, coverage, hot_path_threads, window_lengths
from uavrl.physics.curves.base import Curve, Where, design_prefix
from uavrl.settings import Settings, setting


@dataclass(frozen=True)
class EnergySpec(Settings):
    """``energy.*``: the family's average-power method (``default``: its first) and the sample step."""

    section = "energy"

    method: str = setting("default", doc="default: the curve's physical method (spiral cycle, oval exact); "
                                         "others: spiral leg, oval eq16")
    dt: float = setting(1.0, doc="time between power samples", unit="s", gt=0.0)


@dataclass
class Evaluation:
    """Results for B designs."""

    curve: Curve
    params: Tensor  # (B, D)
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
            "energy_method": self.curve.resolve_method(self.energy.method),
            "energy_dt_s": self.energy.dt,
            "coverage_window": self.spec.window,
            "coverage_horizon_s": self.spec.horizon,
            "coverage_dt_s": self.spec.dt,
            "grid_n": self.spec.grid_n,
            "hole_threshold": self.spec.hole_threshold,
        }

    def design(self, i: int) -> dict[str, float]:
        """Design ``i`` as ``{parameter name: value}``."""
        return {n: float(self.params[i, j]) for j, n in enumerate(self.curve.param_names)}

    def summary(self, i: int) -> dict[str, Any]:
        """The JSON-ready summary of design ``i``."""
        s = self.curve.scenario
        return {
            **self.design(i),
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

    def check_reportable(self, where: Where = "") -> None:
        """Raise ConfigError for the first design whose numbers are not finite or not physically
        possible (P_c outside [0, 1], T_max outside [0, window])."""
        bad = unreportable(self.avg_power_w, self.cov.pc, self.cov.tmax,
                           window_lengths(self.curve, self.spec, self.params)[:, None])
        if bad.any():
            i = int(torch.nonzero(bad)[0])
            design = ", ".join(f"{k}={v:g}" for k, v in self.design(i).items())
            p = float(self.avg_power_w[i])
            raise ConfigError(f"{design_prefix(where, i, len(self))}design {design}: the physics gives no "
                              f"finite, physical result (average power {p:g} W); such a design is outside the "
                              "model's numerical range")


def unreportable(power: Tensor, pc: Tensor, tmax: Tensor, window_s: float | Tensor) -> Tensor:
    """(B,) bool: designs whose average power is not finite, or whose maps hold values
    outside P_c in [0, 1] and T_max in [0, window] (``window_s`` in s: one, or (B, 1) per design)."""
    bad = bad_power(power)
    bad |= ~((pc >= 0) & (pc <= 1)).all(-1)
    bad |= ~((tmax >= 0) & (tmax <= window_s * (1 + 1e-12))).all(-1)
    return bad


def bad_power(power: Tensor) -> Tensor:
    """(B,) bool: average powers that cannot be reported (not finite). The ``leg`` convention of
    the spiral may legitimately be negative (its m A.V term diverges; docs/physics.md)."""
    return ~torch.isfinite(power)


def evaluate_designs(
    curve: Curve,
    params: Tensor,
    energy: EnergySpec = EnergySpec(),
    spec: CoverageSpec = CoverageSpec(),
    device: str | torch.device = "cpu",
) -> Evaluation:
    """Average power (over each design's own period) and coverage maps (over the window of
    ``spec``) for each row of ``params`` (B, D; a design without tau gets Table 1's) in one batched pass.

    Runs under the hot path's thread policy (:mod:`uavrl.physics.threads`): torch on one thread
    for ops of this size, the kernel on the free cores."""
    params = curve.complete(params).reshape(-1, curve.dim)
    curve.check_params(params)
    with hot_path_threads(curve, params.shape[0], spec, device, params):
        power = curve.average_power(params.to(device), energy.method, energy.dt).cpu()
        cov = coverage(curve, params, spec, device)
    return Evaluation(curve, params, energy, spec, power, cov)

