"""Optimiser baselines: ``python -m uavrl.optimize optimizer=cmaes problem=P1 [budget=2000] [seed=0]``.

Runs one optimiser (``conf/optimizer/``: cmaes, de, sobol, random, tpe; :mod:`uavrl.optimizers`) on
the problem's objective at the training resolution (``env.grid_n``, ``env.dt``) through the objective
function the environment uses, for exactly ``budget`` objective evaluations, then re-evaluates the
best ``validate`` designs at the report resolution (``coverage.*``) and writes ``result.json`` in the
schema of ``uavrl.train`` and ``uavrl.scan`` (plus ``convergence.png``, ``best_maps.png``,
``best_paths.png``) into its run folder (default ``runs/optimize/<time>_<problem>_<curve>_<optimizer>_s<seed>``).
An interrupted run restarts from scratch on ``resume=`` (the optimisers keep no checkpoint).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from uavrl import app
from uavrl.config import settings
from uavrl.envs.settings import EnvSettings
from uavrl.errors import check_choice
from uavrl.experiment import DEVICES, Physics, build_physics, build_problem
from uavrl.objective import Budget, BudgetSpent, Objective, search_spec
from uavrl.optimizers import OPTIMIZERS, OptimizerConfig, make_optimizer
from uavrl.physics import CoverageSpec
from uavrl.physics.coverage import resolve_backend
from uavrl.problems import BestTracker, Problem
from uavrl.resources import Limits, batch_that_fits, check_evaluation, check_time, resolution_of
from uavrl.results import solver_result, summary_line, validate, write_figures
from uavrl.runs import RunFolder, strict_json
from uavrl.settings import Settings, setting


@dataclass(frozen=True)
class OptimizeConfig(Settings):
    scenario: Any = None
    curve: Any = None
    energy: Any = None
    coverage: Any = None
    env: Any = None
    problem: Any = None
    optimizer: Any = None
    limits: Any = None
    budget: int = setting(2000, doc="objective evaluations (training resolution)", ge=1, le=10**10, integer=True)
    validate: int = setting(4, doc="best distinct designs re-evaluated at the report resolution", ge=1, le=1000,
                            integer=True)
    seed: int = setting(0, doc="the optimiser's seed", ge=0, le=2**31 - 1, integer=True)
    device: str = setting("cpu", doc="where the physics runs", choices=DEVICES)
    resume: str | None = setting(None, doc="a run folder to continue (restarts it), or auto", optional=True)


@dataclass
class Plan:
    root: OptimizeConfig
    phys: Physics
    problem: Problem
    optimizer: OptimizerConfig
    search: CoverageSpec
    chunk: int


def prepare(cfg: DictConfig) -> Plan:
    root = settings(OptimizeConfig, cfg, "")
    phys = build_physics(cfg)
    problem = build_problem(cfg)
    env = settings(EnvSettings, cfg.env, "env")
    name = check_choice("optimizer.name", cfg.optimizer.get("name"), OPTIMIZERS)
    opt = settings(OPTIMIZERS[name].Config, cfg.optimizer, "optimizer")
    limits = settings(Limits, cfg.limits, "limits")
    search = search_spec(phys, env)
    backend = resolve_backend(search.backend, phys.device, phys.scenario.N)
    res = resolution_of(phys.curve, search, phys.energy)
    check_evaluation(res, limits, backend, {"coverage.dt": env.dt, "coverage.grid_n": env.grid_n,
                                            "energy.dt": phys.energy.dt, "scenario.tau": phys.scenario.tau},
                     what="one design at the training resolution (env.grid_n, env.dt)")
    check_evaluation(resolution_of(phys.curve, phys.coverage, phys.energy), limits, backend,
                     {"coverage.dt": phys.coverage.dt, "coverage.grid_n": phys.coverage.grid_n},
                     what="one design at the report resolution (coverage.*)")
    check_time(root.budget, res, limits, f"budget={root.budget}", "use a smaller budget")
    return Plan(root, phys, problem, opt, search, batch_that_fits(res, limits, backend, 256))


def unit_objective(budget: Budget, phys: Physics, problem: Problem) -> Any:
    """The optimisers' view: points of [0, 1]^D -> the problem's reward objective (finite)."""
    lo, hi = phys.box

    def f(x: np.ndarray) -> np.ndarray:
        params = lo + (hi - lo) * torch.as_tensor(np.atleast_2d(x), dtype=torch.float64)
        value = problem.reward_objective(budget(params)).numpy()
        return np.where(np.isfinite(value), value, 1e30)

    return f


def run(plan: Plan, folder: RunFolder, resumed: bool) -> int:
    from tqdm import tqdm

    p = plan
    tracker = BestTracker(p.problem, keep=p.root.validate)
    budget = Budget(Objective(p.phys, p.problem, p.search, chunk=p.chunk), tracker, p.root.budget)
    f = unit_objective(budget, p.phys, p.problem)
    label = f"{p.optimizer.name} {p.problem.name}/{p.phys.curve.name}"
    with tqdm(total=p.root.budget, desc=label, unit="eval", file=sys.stderr) as bar:
        def counted(x: np.ndarray) -> np.ndarray:
            out = f(x)
            bar.n = tracker.evaluations
            best = tracker.best
            bar.set_postfix_str(f"best {best.objective:.5g} {p.problem.unit}" if best else "", refresh=True)
            return out

        try:
            make_optimizer(p.optimizer, p.phys.curve.dim, p.root.seed).run(counted)
        except BudgetSpent:
            pass
    tracker.close_trace()
    val = validate(p.phys, p.problem, tracker.pool)
    result = solver_result("optimize", p.optimizer.name, p.phys, p.problem, tracker, val, p.search, p.root.seed,
                           budget=p.root.budget, library=OPTIMIZERS[p.optimizer.name].library)
    folder.write_json("result.json", result)
    write_figures(folder, p.phys, val)
    from uavrl.plots import plot_learning_curve

    plot_learning_curve(folder.file("convergence.png"), [(t.evaluations, t.objective) for t in tracker.trace],
                        f"{p.problem.name} best objective [{p.problem.unit}]")
    print(summary_line(result), file=sys.stderr)
    print(strict_json(result, indent=None))
    return 0


ENTRY = app.Entry("optimize", prepare, run, may_change=("limits", "validate", "coverage"), doc=__doc__)


def main(argv: list[str] | None = None) -> int:
    return app.main(ENTRY, argv)


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.optimize import main as _main

    sys.exit(_main())
