"""The energy-outage trade-off: the Pareto front of (worst T_max, average power) over a family's box.

* :func:`dense_front`: every design of an ``n``-point-per-parameter grid over ``curve.box`` (the
  family's feasible set) evaluated at the report resolution; the front is its non-dominated subset
  (the *exact* front at that sampling: no design of the grid is better in both objectives).
* :func:`nsga2_front`: pymoo's NSGA-II on the same batched evaluation, for a budget of evaluations.
* :func:`hypervolume`: pymoo's hypervolume indicator of a front against a reference point, so the
  two fronts can be scored against each other.
* :func:`cheapest_within`: the least power of the front at worst T_max <= T_th: P4's ground truth
  for every T_th at once.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import Tensor

from uavrl.solvers.grid_search import grid, grid_axes
from uavrl.physics import CoverageSpec, EnergySpec, FlightSpec, evaluate_designs
from uavrl.physics.coverage import window_length
from uavrl.physics.evaluator import Evaluation, impossible
from uavrl.physics.curves import Curve
from uavrl.errors import ConfigError
from uavrl.settings import Settings, setting

if TYPE_CHECKING:
    from uavrl.experiment import SearchSpace


@dataclass(frozen=True)
class ParetoSettings(Settings):
    """``pareto.*``: how the fronts are computed."""

    section = "pareto"

    method: str = setting("dense", doc="dense (a grid over the box) | nsga2 (pymoo)", choices=("dense", "nsga2"))
    n: int = setting(61, doc="dense: grid points per parameter", ge=2, le=100_000, integer=True)
    pop_size: int = setting(40, doc="nsga2: population", ge=4, le=100_000, integer=True)
    evaluations: int = setting(2000, doc="nsga2: evaluations (report resolution)", ge=8, le=10**9, integer=True)
    batch: int = setting(64, doc="designs per physics call (lowered to what limits.memory_gib allows)", ge=1,
                         le=1_000_000, integer=True)

    def check(self) -> None:
        if self.method == "nsga2" and self.evaluations % self.pop_size:
            lo = max(self.pop_size, self.evaluations // self.pop_size * self.pop_size)
            raise ConfigError(f"pareto.evaluations={self.evaluations} is not a multiple of pareto.pop_size="
                              f"{self.pop_size} (NSGA-II evaluates whole generations): use {lo} or "
                              f"{lo + self.pop_size}")


@dataclass
class Points:
    """Evaluated designs: parameters (M, D), worst T_max in s (M,), average power in W (M,)."""

    params: np.ndarray
    tmax_s: np.ndarray
    power_w: np.ndarray

    def front(self) -> np.ndarray:
        """Indices of the non-dominated designs, by increasing worst T_max."""
        return pareto_indices(self.tmax_s, self.power_w)


Evaluate = Callable[[Tensor], tuple[np.ndarray, np.ndarray]]


def evaluator(curve: Curve, energy: EnergySpec, spec: CoverageSpec, device: str, batch: int,
              progress: Callable[[int], None] | None = None, flight: FlightSpec = FlightSpec()) -> Evaluate:
    """Designs (M, D) -> (worst T_max in s, average power in W) at resolution ``spec``, in batches;
    a design the physics check refuses (:func:`~uavrl.physics.evaluator.impossible`), or outside the
    flight limits when ``flight.enforce``, gets power NaN, so no front ranks it."""
    window_s, floor_w = window_length(curve, spec), curve.scenario.level_flight_min_power

    def evaluate(params: Tensor) -> tuple[np.ndarray, np.ndarray]:
        tm, pw = [], []
        for i in range(0, params.shape[0], batch):
            ev = evaluate_designs(curve, params[i : i + batch], energy, spec, device, flight)
            t, p = readings(ev, window_s, floor_w)
            tm.append(t)
            pw.append(p)
            if progress is not None:
                progress(len(ev))
        if not tm:
            return np.empty(0), np.empty(0)
        return np.concatenate(tm), np.concatenate(pw)

    return evaluate


def readings(ev: Evaluation, window_s: float, floor_w: float) -> tuple[np.ndarray, np.ndarray]:
    """An evaluation's (worst T_max in s, average power in W) as a front ranks them: power NaN for a
    design the physics check refuses or, when ``flight.enforce``, one outside the flight limits."""
    bad = impossible(ev.avg_power_w, ev.cov.tmax_worst, window_s, floor_w) | ~ev.flight_feasible()
    return ev.cov.tmax_worst.numpy(), torch.where(bad, torch.nan, ev.avg_power_w).numpy()


def pareto_indices(f1: np.ndarray, f2: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats in both objectives (minimised), sorted by f1;
    of points equal in both only the first is kept."""
    ok = np.isfinite(f1) & np.isfinite(f2)
    idx = np.nonzero(ok)[0]
    order = idx[np.lexsort((f2[idx], f1[idx]))]
    keep, best = [], math.inf
    for i in order:
        if f2[i] < best:
            keep.append(i)
            best = f2[i]
    return np.array(keep, dtype=int)


def dense_front(space: SearchSpace, n: int, evaluate: Evaluate) -> Points:
    """Every feasible design of an ``n``-per-parameter grid over the searched parameters' box (the
    rest at their ``curve.*`` values), evaluated; ``params`` are whole designs (M, D)."""
    params = space.expand(grid(grid_axes(space.box, n)))
    params = params[space.curve.feasible(params)]
    tmax, power = evaluate(params)
    return Points(params.numpy(), tmax, power)


def nsga2_front(space: SearchSpace, s: ParetoSettings, evaluate: Evaluate, seed: int) -> Points:
    """pymoo's NSGA-II on (worst T_max, average power) over the searched parameters for
    ``s.evaluations`` evaluations; returns every design it evaluated (its front is :meth:`Points.front`)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.optimize import minimize

    lo, hi = space.box[0].numpy(), space.box[1].numpy()
    seen: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    class TradeOff(PymooProblem):
        def __init__(self) -> None:
            super().__init__(n_var=space.dim, n_obj=2, xl=lo, xu=hi)

        def _evaluate(self, x: np.ndarray, out: dict, *args: object, **kwargs: object) -> None:
            params = space.project(space.expand(torch.as_tensor(x, dtype=torch.float64)))
            tmax, power = evaluate(params)
            seen.append((params.numpy(), tmax, power))
            out["F"] = np.stack((tmax, np.where(np.isfinite(power), power, 1e30)), -1)

    minimize(TradeOff(), NSGA2(pop_size=s.pop_size), ("n_eval", s.evaluations), seed=seed, verbose=False)
    return Points(*(np.concatenate(c) for c in zip(*seen)))


def hypervolume(tmax: np.ndarray, power: np.ndarray, ref: tuple[float, float]) -> float:
    """Area (s W) dominated by the points and bounded by the reference point ``ref`` (pymoo's HV)."""
    from pymoo.indicators.hv import HV

    f = np.stack((tmax, power), -1)
    f = f[(f[:, 0] <= ref[0]) & (f[:, 1] <= ref[1])]
    return float(HV(ref_point=np.array(ref))(f)) if len(f) else 0.0


def cheapest_within(points: Points, t_th: float) -> int | None:
    """Index of the least-power design with worst T_max <= ``t_th`` (None if there is none)."""
    ok = np.nonzero(points.tmax_s <= t_th + 1e-9)[0]
    if ok.size == 0:
        return None
    return int(ok[np.argmin(points.power_w[ok])])
