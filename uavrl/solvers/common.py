"""What every solver checks and builds before it searches: physics, problem, resolutions, resources."""

from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig

from uavrl.configuration.config import settings
from uavrl.envs.env_settings import EnvSettings
from uavrl.configuration.experiment import Physics, build_physics, build_problem, check_search_box, check_searchable
from uavrl.solvers.objective import TRAINING_NAMES, search_spec
from uavrl.physics import CoverageSpec
from uavrl.physics.coverage import resolve_backend
from uavrl.problems import Problem
from uavrl.physics.flight import check_flight_dt
from uavrl.shell.resources import Limits, Resolution, check_evaluation, resolution_of


SEARCH_SECTIONS = ("problem", "env", "limits")
"""The config groups :func:`search_setup` validates with their settings classes after the physics
(``Entry.sections``)."""


@dataclass
class Search:
    """A solver's common ground: the physics, the problem, the MDP settings (``env.*``), the limits,
    the training resolution it searches at, the coverage backend and the size of one evaluation."""

    phys: Physics
    problem: Problem
    env: EnvSettings
    limits: Limits
    spec: CoverageSpec
    backend: str
    resolution: Resolution
    figures: bool


def check_report_resolution(phys: Physics, limits: Limits, backend: str) -> Resolution:
    """One design at the report resolution (``coverage.*``) must fit in memory."""
    res = resolution_of(phys.curve, phys.coverage, phys.energy, phys.extremes())
    check_evaluation(
        res,
        limits,
        backend,
        {
            "coverage.dt": phys.coverage.dt,
            "coverage.grid_n": phys.coverage.grid_n,
            "energy.dt": phys.energy.dt,
            "curve.tau": phys.longest_tau(),
        },
        what="one design at the report resolution (coverage.*)",
        names=phys.tau_names(),
    )
    check_flight_dt(phys.curve, phys.flight, phys.extremes())
    return res


def search_setup(cfg: DictConfig) -> Search:
    """Validate the physics, the problem, ``env.*`` and ``limits.*``, and that one design fits in
    memory at both resolutions."""
    phys = build_physics(cfg)
    check_searchable(phys)
    check_search_box(phys.space)
    problem = build_problem(cfg)
    env = settings(EnvSettings, cfg.env, "env")
    limits = settings(Limits, cfg.limits, "limits")
    spec = search_spec(phys, env)
    backend = resolve_backend(spec.backend, phys.device, phys.scenario.N)
    res = resolution_of(phys.curve, spec, phys.energy, phys.extremes())
    check_evaluation(
        res,
        limits,
        backend,
        {
            "coverage.dt": env.dt,
            "coverage.grid_n": env.grid_n,
            "energy.dt": phys.energy.dt,
            "curve.tau": phys.longest_tau(),
        },
        what="one design at the training resolution (env.grid_n, env.dt)",
        names={**TRAINING_NAMES, **phys.tau_names()},
    )
    check_report_resolution(phys, limits, backend)
    return Search(phys, problem, env, limits, spec, backend, res, bool(cfg.get("figures", True)))
