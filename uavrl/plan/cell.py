"""One cell of a plan: the (worst T_max, average power) front of one family in one scenario, searched
at the search resolution (``env.grid_n``, ``env.dt``) and validated at the report resolution
(``coverage.*``). Written as ``cell.json`` into the cell's run folder; the planner
(:mod:`uavrl.plan.__main__`) runs these jobs as Hydra multiruns and assembles them.

Every design on the searched front is evaluated again at the report resolution, and only those
numbers answer a cap (:mod:`uavrl.plan.assemble`): a design whose worst T_max meets a cap only at the
coarse search resolution is never reported as meeting it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from uavrl import app
from uavrl.config import settings
from uavrl.errors import ConfigError
from uavrl.experiment import Physics, build_physics
from uavrl.lazy import lazy_import
from uavrl.physics.bounds import covering_bound
from uavrl.physics.coverage import resolve_backend, window_length
from uavrl.plan.settings import CellSettings, PlanConfig, PlanSettings
from uavrl.resources import RUN_FILES_BYTES, Outputs, batch_that_fits, check_evaluation, check_time, resolution_of
from uavrl.runs import RunFolder
from uavrl.physics import evaluate_designs
from uavrl.solvers.front import FrontPlan, compute_front, front_plan, readings

torch = lazy_import("torch", globals())  # imported on first use (uavrl/lazy.py)

CELL_FILE = "cell.json"
POINT_BYTES = 512
"""One validated design in cell.json (its parameters and four readings), with slack."""

progress: Callable[[int], None] | None = None
"""Called with 1 after each cell finishes in this process (the planner's overall progress bar)."""


@dataclass
class CellPlan:
    cell: CellSettings
    front: FrontPlan
    batch: int  # designs per physics call at the report resolution
    most_validated: int  # an upper bound on the front's size


def cell_config(cfg: DictConfig, cell: CellSettings) -> DictConfig:
    """A copy of ``cfg`` whose ``scenario.*`` is the cell's (``cfg`` is left as composed, so the run
    folder records the command's config)."""
    out = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    for key, value in cell.scenario_values().items():
        out.scenario[key] = value
    return out


def prepare(cfg: DictConfig) -> CellPlan:
    root = settings(PlanConfig, cfg, "")
    settings(PlanSettings, cfg.plan, "plan")
    cell = root.cell
    local = cell_config(cfg, cell)
    try:
        phys = build_physics(local)
    except ConfigError as e:
        raise ConfigError(f"{cell.label}: {e}") from None
    from uavrl.envs.env_settings import EnvSettings
    from uavrl.objective import search_spec

    spec = search_spec(phys, settings(EnvSettings, local.env, "env"))
    front = front_plan(local, phys, root.seed, spec)
    # the front holds at most one design per distinct worst T_max of the search resolution
    most = int(min(front.total, window_length(phys.curve, spec, phys.extremes()) / spec.dt + 2))
    res = resolution_of(phys.curve, phys.coverage, phys.energy, phys.extremes())
    backend = resolve_backend(phys.coverage.backend, phys.device, phys.scenario.N)
    check_evaluation(res, front.limits, backend, {"coverage.dt": phys.coverage.dt,
                                                  "coverage.grid_n": phys.coverage.grid_n})
    check_time(most, res, front.limits, f"validating up to {most} front designs of {cell.label} "
               "at the report resolution", "use a coarser coverage.* or env.dt")
    return CellPlan(cell, front, batch_that_fits(res, front.limits, backend, front.pareto.batch), most)


@dataclass(frozen=True)
class CellFacts:
    """What a cell's scenario and family fix, computed from the plan's config and the cell's key
    (never read from its cell.json): what every cell.json is checked against when it is read back."""

    window_s: float  # the coverage window T_max is read over (s)
    floor_w: float  # the scenario's level-flight floor (W)
    tmax_zero_impossible: bool  # the static covering bound certifies worst T_max = 0 impossible
    curve: Any  # the family (its parameters and their allowed ranges: Curve.check_params)


def cell_facts(cfg: DictConfig, cell: CellSettings) -> CellFacts:
    """The :class:`CellFacts` of ``cell`` under ``cfg`` (the plan's config of one family's jobs);
    ConfigError (one line) when the cell is no scenario of that config."""
    phys = build_physics(cell_config(cfg, cell))
    return CellFacts(window_length(phys.curve, phys.coverage, phys.extremes()), phys.scenario.level_flight_min_power,
                     bool(covering_bound(phys.scenario)["tmax_zero_impossible"]), phys.curve)


def outputs(plan: CellPlan) -> Outputs:
    """cell.json (every validated design) and the run's files."""
    return Outputs(plan.most_validated * POINT_BYTES + 8192 + RUN_FILES_BYTES, plan.front.limits,
                   f"{plan.cell.label}", "use a coarser env.dt")


def summary(phys: Physics, cell: CellSettings, spec: Any) -> dict[str, Any]:
    """What every cell.json states beside its designs: the scenario in force, the bounds, the resolutions."""
    sc = phys.scenario
    return {
        "cell": {"N": cell.N, "mode": cell.mode, "requirement": cell.requirement, "channels": cell.channels,
                 "rho": cell.rho, "H": cell.H, "assignment": cell.assignment},
        "scenario": {"gamma_db": sc.gamma_db, "threshold": sc.threshold,
                     "channels": None if sc.channels is None else list(sc.channels), "n_channels": sc.n_channels,
                     "assignment": sc.assignment,
                     "gamma_eff_db": 10.0 * float(np.log10(sc.gamma_eff)), "coverage_radius_m": sc.coverage_radius},
        "curve": phys.curve.name, "searched": list(phys.space.names),
        "floor_w": sc.level_flight_min_power,
        "flight_enforced": phys.flight.enforce,
        "covering": covering_bound(sc),
        "window_s": window_length(phys.curve, phys.coverage, phys.extremes()),
        "search_resolution": {"grid_n": spec.grid_n, "dt_s": spec.dt},
        "report_resolution": {"grid_n": phys.coverage.grid_n, "dt_s": phys.coverage.dt},
    }


def _number(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def run(plan: CellPlan, folder: RunFolder, resumed: bool) -> int:
    from uavrl.progress import progress_bar

    p = plan.front.phys
    with progress_bar(total=plan.front.total, desc=plan.cell.label + f" {p.curve.name}", unit="design",
                      leave=False) as bar:
        points = compute_front(plan.front, bar.update)
    front = points.front()
    params = torch.as_tensor(points.params[front], dtype=torch.float64)
    window_s, floor_w = window_length(p.curve, p.coverage, p.extremes()), p.scenario.level_flight_min_power
    validated = []
    for lo in range(0, params.shape[0], plan.batch):  # every front design again, at the report resolution
        ev = evaluate_designs(p.curve, params[lo : lo + plan.batch], p.energy, p.coverage, p.device, p.flight)
        tmax, power = readings(ev, window_s, floor_w)
        for i in range(len(ev)):
            k = front[lo + i]
            validated.append({"design": ev.design(i), "search_tmax_s": float(points.tmax_s[k]),
                              "search_power_w": float(points.power_w[k]), "tmax_worst_s": _number(tmax[i]),
                              "avg_power_w": _number(power[i]), "flight": ev.flight_summary(i)})
    folder.write_json(CELL_FILE, {**summary(p, plan.cell, plan.front.resolution),
                                  "evaluations": int(points.params.shape[0]), "validated": validated})
    if progress is not None:
        progress(1)
    return 0


ENTRY = app.Entry("plan", prepare, run, may_change=("limits", "pareto.batch", "plan"), doc=__doc__,
                  outputs=(CELL_FILE,), writes=outputs, continues_alone=False,
                  sections=("env", "pareto", "limits"))
