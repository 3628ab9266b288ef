"""The optimiser solver behind ``python -m uavrl.optimize`` (and the baselines of ``uavrl.compare``).

One optimiser (:mod:`uavrl.optimizers`) on the problem's objective at the training resolution
through the objective function the environment uses, for exactly ``budget`` evaluations; then the
best ``validate`` designs are re-evaluated at the report resolution (:mod:`uavrl.reporting.results`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import DictConfig

from uavrl.configuration.config import settings
from uavrl.core.errors import check_choice
from uavrl.configuration.experiment import Physics, SeededSearchConfig
from uavrl.core.lazy import lazy_import, require
from uavrl.solvers.objective import Budget, BudgetSpent, Objective
from uavrl.optimizers import OPTIMIZERS, OptimizerConfig, make_optimizer
from uavrl.physics import CoverageSpec
from uavrl.problems import BestTracker, Problem
from uavrl.shell.resources import Limits, Outputs, batch_that_fits, check_time, note_imports, solver_outputs
from uavrl.reporting.results import solver_result, summary_line, validate, write_figures
from uavrl.shell.runs import RunFolder
from uavrl.core.settings import Settings, setting
from uavrl.solvers.common import SEARCH_SECTIONS, search_setup

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)


def budget_setting() -> Any:
    return setting(2000, doc="objective evaluations (training resolution), exactly", ge=1, le=10**10, integer=True)


def validate_setting() -> Any:
    return setting(4, doc="best distinct designs re-evaluated at the report resolution", ge=1, le=1000, integer=True)


@dataclass(frozen=True)
class BudgetKeys(Settings):
    """The root keys of a budgeted solver (``budget``, ``validate``)."""

    budget: int = budget_setting()
    validate: int = validate_setting()


@dataclass(frozen=True)
class OptimizeConfig(SeededSearchConfig):
    """``conf/optimize.yaml``: its own keys (the groups are validated by their own classes)."""

    optimizer: Any = None
    budget: int = budget_setting()
    validate: int = validate_setting()


@dataclass
class Job:
    seed: int
    keys: BudgetKeys
    phys: Physics
    problem: Problem
    optimizer: OptimizerConfig
    search: CoverageSpec
    chunk: int
    figures: bool = True
    limits: Limits | None = None
    name: str = ""
    """The solver's name in results and summaries (a comparison's ``solver.name``, e.g. ``cmaes_bipop``);
    empty: the optimiser's."""


def prepare(cfg: DictConfig) -> Job:
    keys = BudgetKeys(budget=cfg.budget, validate=cfg.validate)
    base = search_setup(cfg)
    name = check_choice("optimizer.name", cfg.optimizer.get("name"), OPTIMIZERS)
    opt = settings(OPTIMIZERS[name].Config, cfg.optimizer, "optimizer")
    if OPTIMIZERS[name].extra:
        require(OPTIMIZERS[name].imports[0], OPTIMIZERS[name].extra, f"optimizer={name}")
    res = base.resolution
    check_time(keys.budget, res, base.limits, f"budget={keys.budget}", "use a smaller budget")
    note_imports(*OPTIMIZERS[name].imports)
    return Job(
        int(cfg.seed),
        keys,
        base.phys,
        base.problem,
        opt,
        base.spec,
        batch_that_fits(res, base.limits, base.backend, 256),
        base.figures,
        base.limits,
    )


def outputs(job: Job) -> Outputs:
    """result.json (trace and validated candidates) and three figures (best maps, paths, convergence)."""
    return solver_outputs(
        job.keys.budget,
        job.keys.validate,
        3 if job.figures else 0,
        job.limits,
        f"an optimisation of budget={job.keys.budget}",
        "use a smaller budget or validate",
    )


def unit_objective(budget: Budget, phys: Physics, problem: Problem) -> Any:
    """The optimisers' view: points of [0, 1]^S over the searched parameters' box -> the problem's
    reward objective (finite); the unsearched parameters stay at their ``curve.*`` values."""
    lo, hi = phys.space.box

    def f(x: np.ndarray) -> np.ndarray:
        params = phys.space.expand(lo + (hi - lo) * torch.as_tensor(np.atleast_2d(x), dtype=torch.float64))
        value = problem.reward_objective(budget(params)).numpy()
        return np.where(np.isfinite(value), value, 1e30)

    return f


def unit_start(phys: Physics) -> np.ndarray:
    """The design in ``curve.*`` as a point of the searched box normalised to [0, 1]^S (clipped)."""
    lo, hi = phys.space.box
    x = (phys.space.restrict(phys.design)[0] - lo) / (hi - lo)
    return x.clamp(0.0, 1.0).numpy()


def run(job: Job, folder: RunFolder, resumed: bool) -> int:
    from uavrl.core.progress import progress_bar

    p = job
    tracker = BestTracker(p.problem, keep=p.keys.validate)
    budget = Budget(Objective(p.phys, p.problem, p.search, chunk=p.chunk), tracker, p.keys.budget)
    f = unit_objective(budget, p.phys, p.problem)
    label = f"{p.optimizer.name} {p.problem.name}/{p.phys.curve.name}"
    with progress_bar(total=p.keys.budget, desc=label, unit="eval") as bar:

        def counted(x: np.ndarray) -> np.ndarray:
            out = f(x)
            bar.set_postfix_str(tracker.best_words(), refresh=False)
            bar.update(tracker.evaluations - bar.n)
            return out

        try:
            make_optimizer(p.optimizer, p.phys.space.dim, p.seed, start=unit_start(p.phys)).run(counted)
        except BudgetSpent:
            pass
    tracker.close_trace()
    val = validate(p.phys, p.problem, tracker.candidates())
    result = solver_result(
        "optimizer",
        p.name or p.optimizer.name,
        p.phys,
        p.problem,
        tracker,
        val,
        p.search,
        p.seed,
        budget=p.keys.budget,
        library=OPTIMIZERS[p.optimizer.name].library,
    )
    folder.write_json("result.json", result.to_json())
    if p.figures:
        from uavrl.reporting.plots import plot_best_so_far

        write_figures(folder, p.phys, val, result)
        plot_best_so_far(
            folder.file("convergence.png"),
            tracker.trace,
            p.problem,
            f"{p.name or p.optimizer.name} on {p.problem.name}/{p.phys.curve.name}: best so far in "
            f"{p.problem.name}'s order (training resolution)",
        )
    print(summary_line(result, folder.path))
    return 0


MAY_CHANGE = ("limits", "validate", "coverage", "figures")
"""Keys a resumed optimisation may change (it restarts from scratch: the optimisers keep no checkpoint)."""
SECTIONS = (*SEARCH_SECTIONS, "optimizer")
"""The config groups ``prepare`` validates with their settings classes (``Entry.sections``)."""
