"""The energy-outage trade-off: the Pareto front of (worst T_max, average power) over a family's box.

* :func:`dense_front`: every design of an ``n``-point-per-parameter grid over ``curve.box`` (the
  family's feasible set) evaluated at the report resolution; the front is its non-dominated subset
  (the *exact* front at that sampling: no design of the grid is better in both objectives).
* :func:`nsga2_front`: pymoo's NSGA-II on the same batched evaluation, for a budget of evaluations
  (pymoo is optional: ``pip install 'uavrl[pymoo]'``).
* ``pareto.method=rings`` (:func:`ring_front_designs`): the formation family's two concentric rings
  at their own speeds, by construction (:func:`uavrl.physics.formations.ring_designs`).
* :func:`hypervolume`: the exact 2-D hypervolume of a front against a reference point (the area
  pymoo's indicator gives), so the two fronts can be scored against each other.
* :func:`cheapest_within`: the least power of the front at worst T_max <= T_th: P4's ground truth
  for every T_th at once.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from uavrl.core.lazy import lazy_import, require
from uavrl.solvers.refined_grid import grid, grid_axes
from uavrl.physics import CoverageSpec, EnergySpec, FlightSpec, evaluate_designs
from uavrl.physics.coverage import window_length
from uavrl.physics.evaluator import Evaluation, impossible
from uavrl.physics.curves import Curve
from uavrl.core.errors import ConfigError
from uavrl.core.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from omegaconf import DictConfig
    from torch import Tensor

    from uavrl.configuration.experiment import Physics, SearchSpace
    from uavrl.shell.resources import Limits


@dataclass(frozen=True)
class ParetoSettings(Settings):
    """``pareto.*``: how the fronts are computed."""

    section = "pareto"

    method: str = setting(
        "dense",
        doc="dense (a grid over the box) | nsga2 (pymoo) | rings (two concentric rings of "
        "curve=formation with curve.per_uav=[r,turns,theta], uavrl.physics.formations.ring_designs)",
        choices=("dense", "nsga2", "rings"),
    )
    n: int = setting(61, doc="dense: grid points per parameter", ge=2, le=100_000, integer=True)
    pop_size: int = setting(40, doc="nsga2: population", ge=4, le=100_000, integer=True)
    evaluations: int = setting(2000, doc="nsga2: evaluations (report resolution)", ge=8, le=10**9, integer=True)
    batch: int = setting(
        64, doc="designs per physics call (lowered to what limits.memory_gib allows)", ge=1, le=1_000_000, integer=True
    )
    start: str = setting(
        "box",
        choices=("box", "design"),
        doc="nsga2's first population: spread over the box (pymoo's sampling) | around the design "
        "in curve.* (the design and Gaussian steps of pareto.spread of the box)",
    )
    spread: float = setting(
        0.01, doc="nsga2 with start=design: the first population's step, a fraction of the box", gt=0.0, le=1.0
    )

    def check(self) -> None:
        if self.method == "nsga2" and self.evaluations % self.pop_size:
            lo = max(self.pop_size, self.evaluations // self.pop_size * self.pop_size)
            raise ConfigError(
                f"pareto.evaluations={self.evaluations} is not a multiple of pareto.pop_size="
                f"{self.pop_size} (NSGA-II evaluates whole generations): use {lo} or "
                f"{lo + self.pop_size}"
            )


@dataclass
class Points:
    """Evaluated designs: parameters (M, D), worst T_max in s (M,), average power in W (M,)."""

    params: np.ndarray
    tmax_s: np.ndarray
    power_w: np.ndarray

    def front(self) -> np.ndarray:
        """Indices of the non-dominated designs, by increasing worst T_max."""
        return pareto_indices(self.tmax_s, self.power_w)


Evaluate = Callable[["Tensor"], tuple[np.ndarray, np.ndarray]]


def evaluator(
    curve: Curve,
    energy: EnergySpec,
    spec: CoverageSpec,
    device: str,
    batch: int,
    progress: Callable[[int], None] | None = None,
    flight: FlightSpec = FlightSpec(),
) -> Evaluate:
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


RINGS_PER_UAV = ("r", "turns", "theta")
"""What ``pareto.method=rings`` needs of the family: curve=formation, each UAV its own radius, laps, angle."""


def ring_front_designs(phys: Physics) -> Tensor:
    """The designs (M, D) of ``pareto.method=rings``: :func:`uavrl.physics.formations.ring_designs`
    for ``phys``'s fleet and cell; ConfigError (one line) for a family that cannot fly them."""
    import torch

    from uavrl.physics.formations import ring_designs

    c = phys.curve
    if c.name != "formation" or tuple(c.per_uav) != RINGS_PER_UAV:
        raise ConfigError(
            f"pareto.method=rings flies two concentric rings of the formation family, each UAV its own "
            f"radius, laps and angle; curve={c.name} curve.per_uav=[{','.join(c.per_uav)}]: use curve=formation "
            f"curve.per_uav=[{','.join(RINGS_PER_UAV)}]"
        )
    if phys.scenario.N < 2:
        raise ConfigError(
            "pareto.method=rings needs a second ring: scenario.N=1: allowed scenario.N >= 2 "
            "(one UAV's fronts: pareto.method=dense)"
        )
    params = torch.as_tensor(ring_designs(phys.scenario.N, phys.scenario.rho), dtype=torch.float64)
    return params[c.feasible(params)]


def first_population(space: SearchSpace, size: int, spread: float, seed: int) -> np.ndarray:
    """(size, S): the design in ``curve.*`` (searched coordinates) and ``size - 1`` Gaussian steps of
    ``spread`` x the box's width around it, clipped to the box (NSGA-II's ``pareto.start=design``)."""
    lo, hi = space.box[0].numpy(), space.box[1].numpy()
    centre = space.restrict(space.design)[0].numpy()
    rng = np.random.default_rng(seed)
    x = centre + spread * (hi - lo) * rng.standard_normal((size, space.dim))
    x[0] = centre
    return np.clip(x, lo, hi)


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

    algorithm = (
        NSGA2(pop_size=s.pop_size)
        if s.start == "box"
        else NSGA2(pop_size=s.pop_size, sampling=first_population(space, s.pop_size, s.spread, seed))
    )
    minimize(TradeOff(), algorithm, ("n_eval", s.evaluations), seed=seed, verbose=False)
    return Points(*(np.concatenate(c) for c in zip(*seen)))


@dataclass
class FrontJob:
    """A front to compute: the physics, ``pareto.*``, the seed, the batch, how many designs, the limits."""

    phys: Physics
    pareto: ParetoSettings
    seed: int
    batch: int
    total: int
    limits: Limits | None = None
    spec: CoverageSpec | None = None
    """The resolution the front is computed at (None: the report resolution ``coverage.*``)."""

    @property
    def resolution(self) -> CoverageSpec:
        return self.phys.coverage if self.spec is None else self.spec


def front_job(cfg: DictConfig, phys: Physics, seed: int, spec: CoverageSpec | None = None) -> FrontJob:
    """The front of ``phys``'s searched parameters under ``pareto.*`` and ``limits.*`` at resolution
    ``spec`` (None: ``coverage.*``; else the training resolution, ``env.*``), its memory and time checked; ConfigError (one line) when it does
    not fit."""
    from uavrl.configuration.config import settings
    from uavrl.configuration.experiment import check_search_box, check_searchable
    from uavrl.physics.coverage import resolve_backend
    from uavrl.physics.flight import check_flight_dt
    from uavrl.shell.resources import (
        Limits,
        batch_that_fits,
        check_evaluation,
        check_memory,
        check_time,
        grid_fix,
        grid_hint,
        note_imports,
        resolution_of,
    )

    check_searchable(phys)
    s = settings(ParetoSettings, cfg.pareto, "pareto")
    if s.method == "nsga2":  # (a dense grid and the rings evaluate only feasible designs)
        check_search_box(phys.space)
    limits = settings(Limits, cfg.limits, "limits")
    at = phys.coverage if spec is None else spec
    backend = resolve_backend(at.backend, phys.device, phys.scenario.N)
    res = resolution_of(phys.curve, at, phys.energy, phys.extremes())
    from uavrl.solvers.objective import TRAINING_NAMES

    check_evaluation(
        res,
        limits,
        backend,
        {
            "coverage.dt": at.dt,
            "coverage.grid_n": at.grid_n,
            "energy.dt": phys.energy.dt,
            "curve.tau": phys.longest_tau(),
        },
        names={**({} if spec is None else TRAINING_NAMES), **phys.tau_names()},
    )
    check_flight_dt(phys.curve, phys.flight, phys.extremes())
    dim = phys.space.dim  # the searched parameters (curve.search)
    if s.method == "rings":  # at most a thousand designs of its own construction: no memory to check
        total = int(ring_front_designs(phys).shape[0])
    else:
        total = s.n**dim if s.method == "dense" else s.evaluations
    per_design = 8.0 * (2 * phys.curve.dim + 4)  # its parameters (grid and record), T_max, power, front index
    if s.method == "dense":
        fit = int((limits.memory_bytes() / per_design) ** (1 / dim))
        check_memory(
            total * per_design,
            limits,
            f"a dense front of {s.n}^{dim} designs",
            grid_hint("pareto.n", fit, dim, "use pareto.method=nsga2 or search fewer (curve.search)"),
            grid_fix("pareto.n", fit),
        )
    elif s.method == "nsga2":  # every evaluation is kept; NSGA-II's sorting compares parents and offspring pairwise
        check_memory(
            total * per_design + 8.0 * (2 * s.pop_size) ** 2,
            limits,
            f"NSGA-II with pareto.pop_size={s.pop_size}, pareto.evaluations={s.evaluations}",
            "use a smaller pareto.pop_size / pareto.evaluations",
        )
    check_time(
        total,
        res,
        limits,
        f"the {s.method} front ({total} designs at {at.grid_n}^2 points, dt {at.dt:g} s)",
        "use a smaller pareto.n / pareto.evaluations or a coarser resolution",
    )
    if s.method == "nsga2":
        require("pymoo", "pymoo", "pareto.method=nsga2")
        note_imports("pymoo.algorithms.moo.nsga2", "pymoo.optimize")
    return FrontJob(phys, s, seed, batch_that_fits(res, limits, backend, s.batch), total, limits, spec)


def compute_front(job: FrontJob, progress: Callable[[int], None] | None = None) -> Points:
    """Every design the front's method evaluates (:class:`Points`; its front is ``points.front()``)."""
    p, s = job.phys, job.pareto
    evaluate = evaluator(p.curve, p.energy, job.resolution, p.device, job.batch, progress, p.flight)
    if s.method == "dense":
        return dense_front(p.space, s.n, evaluate)
    if s.method == "rings":
        params = ring_front_designs(p)
        tmax, power = evaluate(params)
        return Points(params.numpy(), tmax, power)
    return nsga2_front(p.space, s, evaluate, job.seed)


def hypervolume(tmax: np.ndarray, power: np.ndarray, ref: tuple[float, float]) -> float:
    """Area (s W) dominated by the points (worst T_max in s, power in W) and bounded by the reference
    point ``ref``: the union of the boxes [t, ref_t] x [p, ref_p], swept in T_max order (exact in 2-D;
    points beyond ``ref`` in either objective add nothing)."""
    t, p = np.asarray(tmax, dtype=float), np.asarray(power, dtype=float)
    keep = (t <= ref[0]) & (p <= ref[1])
    t, p = t[keep], p[keep]
    if not len(t):
        return 0.0
    order = np.argsort(t, kind="stable")
    t, low = t[order], np.minimum.accumulate(p[order])  # the least power of the points up to each T_max
    widths = np.diff(np.append(t, ref[0]))
    return float(np.sum(widths * (ref[1] - low)))


def cheapest_within(points: Points, t_th: float) -> int | None:
    """Index of the least-power design with worst T_max <= ``t_th`` (None if there is none)."""
    ok = np.nonzero(points.tmax_s <= t_th + 1e-9)[0]
    if ok.size == 0:
        return None
    return int(ok[np.argmin(points.power_w[ok])])
