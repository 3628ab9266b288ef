"""The ground-truth solver behind ``python -m uavrl.scan`` (and the reference of ``uavrl.compare``).

The search of :mod:`uavrl.solvers.refined_grid` (coarse grid at the training resolution, local refinement)
through the shared objective, then the best candidates re-evaluated at the report resolution, where
the optimum is chosen; ``result.json`` in the schema of every solver, plus the landscape.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import DictConfig

from uavrl.configuration.config import settings
from uavrl.configuration.experiment import Physics, SearchConfig, SearchSpace
from uavrl.core.lazy import lazy_import
from uavrl.solvers.refined_grid import ScanSettings, search, zoom
from uavrl.solvers.objective import Objective
from uavrl.physics import CoverageSpec
from uavrl.problems import BestTracker, Candidate, Problem, Scores
from uavrl.problems.base import nan_as_inf
from uavrl.shell.resources import (
    Limits,
    Outputs,
    batch_that_fits,
    check_memory,
    check_time,
    grid_fix,
    grid_hint,
    note_imports,
    resolution_of,
    solver_outputs,
)
from uavrl.reporting.results import solver_result, summary_line, validate, write_figures
from uavrl.reporting.records import SolverResult
from uavrl.shell.runs import RunFolder
from uavrl.solvers.common import SEARCH_SECTIONS, search_setup

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)


@dataclass(frozen=True)
class ScanConfig(SearchConfig):
    """``conf/scan.yaml``: its own keys (the groups are validated by their own classes)."""

    scan: Any = None


@dataclass
class Subspace:
    """The scan's view of the searched parameters (``curve.search``): it grids, zooms and scores
    their coordinates (M, S) while the objective and the tracker see whole designs (M, D)."""

    objective: Objective
    tracker: BestTracker

    @property
    def problem(self) -> Problem:
        return self.tracker.problem

    @property
    def space(self) -> SearchSpace:
        return self.objective.phys.space

    def __call__(self, x: torch.Tensor) -> Scores:
        return self.objective(self.space.expand(x))

    def update(self, x: torch.Tensor, scores: Scores) -> None:
        self.tracker.update(self.space.expand(x), scores)

    def project(self, x: torch.Tensor) -> torch.Tensor:
        return self.space.restrict(self.space.project(self.space.expand(x)))

    def feasible(self, x: torch.Tensor) -> torch.Tensor:
        return self.objective.phys.curve.feasible(self.space.expand(x))


@dataclass
class Job:
    phys: Physics
    problem: Problem
    scan: ScanSettings
    search: CoverageSpec
    batch: int
    coarse: int
    figures: bool = True
    limits: Limits | None = None


def prepare(cfg: DictConfig) -> Job:
    base = search_setup(cfg)
    phys, limits, res = base.phys, base.limits, base.resolution
    s = settings(ScanSettings, cfg.scan, "scan")
    dim = phys.space.dim  # a grid over the searched parameters only (3 with tau: a 3-D grid)
    coarse = s.n**dim
    per_design = 16 * 8.0  # its parameters and scores, twice (grid and landscape)
    fit = int((limits.memory_bytes() / per_design) ** (1 / dim))
    instead = "search fewer (curve.search) or use uavrl.optimize"
    check_memory(
        coarse * per_design,
        limits,
        f"a coarse grid of {s.n}^{dim} designs",
        grid_hint("scan.n", fit, dim, instead),
        grid_fix("scan.n", fit),
    )

    def fit_n(per_s: float) -> str:  # the coarse grid that fits at ``per_s`` seconds per design
        n = (limits.hours * 3600 / max(per_s, 1e-300)) ** (1 / dim)
        return grid_hint("scan.n", int(min(n, 1e9)), dim, instead)

    check_time(coarse + s.refine_evaluations(dim), res, limits, f"the scan ({s.n}^{dim} coarse designs)", fit_n)
    report = resolution_of(phys.curve, phys.coverage, phys.energy, phys.extremes())
    if s.refine == "local":
        note_imports("scipy.optimize")
    check_time(
        3 * s.validate + s.polish_evaluations(dim),
        report,
        limits,  # validation, polish, re-validation
        f"the validation and polish at the report resolution (scan.polish_top={s.polish_top})",
        "lower scan.polish_top, scan.polish_levels or scan.zoom_n, or coarsen coverage.grid_n / coverage.dt",
    )
    batch = batch_that_fits(res, limits, base.backend, s.batch)
    return Job(phys, base.problem, s, base.spec, batch, coarse, base.figures, limits)


def outputs(job: Job) -> Outputs:
    """result.json (trace, validated candidates), landscape.npz (the coarse grid's objective, float64,
    and its axes) and three figures (landscape, best maps, best paths)."""
    dim = job.phys.space.dim
    evaluations = job.coarse + job.scan.refine_evaluations(dim)
    landscape = 8.0 * job.coarse + 8.0 * job.scan.n * dim
    return solver_outputs(
        evaluations,
        job.scan.validate,
        3 if job.figures else 0,
        job.limits,
        f"the scan ({job.scan.n}^{dim} coarse designs)",
        "use a smaller scan.n or scan.validate",
        extra=landscape,
    )


def run(job: Job, folder: RunFolder, resumed: bool) -> int:
    from uavrl.core.progress import progress_bar

    p = job
    objective = Objective(p.phys, p.problem, p.search, chunk=p.batch)
    tracker = BestTracker(p.problem, keep=p.scan.validate)
    most = p.coarse + p.scan.refine_evaluations(p.phys.space.dim)  # until the search knows better
    with progress_bar(total=most, desc=f"scan {p.problem.name}/{p.phys.curve.name}", unit="design") as bar:

        def progress(left: int) -> None:  # the total: what is spent and the most still to come
            bar.total = tracker.evaluations + left
            bar.update(tracker.evaluations - bar.n)

        sub = Subspace(objective, tracker)
        axes, landscape = search(sub, sub, sub.project, sub.feasible, p.phys.space.box, p.scan, progress)
    tracker.close_trace()
    val = validate(p.phys, p.problem, tracker.candidates())
    report_evaluations = len(val.ev)
    polished, polish_evaluations = polish(p, val)
    report_evaluations += polish_evaluations
    if polished:
        val = validate(
            p.phys,
            p.problem,
            [
                *(Candidate(list(map(float, val.ev.params[int(i)])), val.search[int(i)], 0) for i in val.order),
                *polished,
            ],
        )
        report_evaluations += len(val.ev)
    result = solver_result(
        "scan",
        f"scan_{p.scan.refine}",
        p.phys,
        p.problem,
        tracker,
        val,
        p.search,
        None,
        scan={
            "n": p.scan.n,
            "refine": p.scan.refine,
            "coarse_designs": int(torch.isfinite(landscape).sum()),
            "polish_seeds": 2 * p.scan.polish_top if polished else 0,
        },
        validation_evaluations=report_evaluations,
    )
    folder.write_json("result.json", result.to_json())
    folder.write_npz(
        "landscape.npz",
        objective=landscape.numpy(),
        param_names=np.array(p.phys.space.names),
        **{f"axis_{n}": a.numpy() for n, a in zip(p.phys.space.names, axes)},
    )
    if p.figures:
        plot_landscape(folder.file("landscape.png"), p.phys, p.problem, axes, landscape, result)
        write_figures(folder, p.phys, val, result)
    print(summary_line(result, folder.path))
    return 0


def polish(p: Job, val: Any) -> tuple[list[Candidate], int]:
    """Zoomed grids at the report resolution (:mod:`uavrl.solvers.refined_grid`) around the best validated
    designs under the problem's order and by the number its reward penalises (a capped problem's
    cheap designs just over the cap at the report resolution, with feasible ones next to them);
    returns the best designs found (scored at the report resolution) and the evaluations spent."""
    k = p.scan.polish_top
    if k == 0:
        return [], 0
    tracker = BestTracker(p.problem, keep=p.scan.validate)
    sub = Subspace(Objective(p.phys, p.problem, p.phys.coverage, chunk=p.batch), tracker)
    box = p.phys.space.box
    cell = (box[1] - box[0]) / (p.scan.n - 1)
    penalised = torch.argsort(nan_as_inf(p.problem.reward_objective(val.scores)), stable=True)
    seeds = list(dict.fromkeys([*val.order[:k].tolist(), *penalised[:k].tolist()]))
    for i in seeds:
        centre = p.phys.space.restrict(val.ev.params[i])[0]
        zoom(sub, sub, sub.project, box, centre, cell, p.scan.zoom_n, p.scan.polish_levels)
    return tracker.candidates(), tracker.evaluations


def plot_landscape(
    path: Any, phys: Physics, problem: Problem, axes: list[torch.Tensor], landscape: torch.Tensor, result: SolverResult
) -> None:
    """The coarse objective over the first two searched parameters (the minimum over any others),
    with the validated candidates, the optimum and the paper's design for the problem marked."""
    from uavrl.reporting.paper_tables import paper_designs
    from uavrl.reporting.plots import log_colour_bar, log_norm, plt

    names = phys.space.names
    z = landscape.numpy()
    if z.ndim > 2:
        z = z.reshape(z.shape[0], z.shape[1], -1).min(-1)
    if z.ndim == 1:
        z = z[:, None]
    z = np.where(np.isfinite(z), z, np.nan)
    fig, ax = plt.subplots(figsize=(6.4, 5.0), constrained_layout=True)
    finite = z[np.isfinite(z)]
    norm, extend = None, "neither"
    if (
        finite.size and finite.min() > 0 and finite.max() / finite.min() > 20
    ):  # robust log limits (uavrl.reporting.plots)
        norm, extend = log_norm(finite.tolist())
    x = axes[1].numpy() if len(axes) > 1 else np.array([0.0])
    cmap = plt.get_cmap("viridis")
    im = ax.pcolormesh(x, axes[0].numpy(), z, shading="auto", norm=norm, cmap=cmap)
    label = f"{problem.name} objective [{problem.unit}] (training resolution)"
    if norm is None:
        fig.colorbar(im, ax=ax, label=label)
    else:
        log_colour_bar(fig, ax, cmap, norm, extend, label)
    j1 = 1 if len(names) > 1 else 0
    cands = [c.design for c in result.candidates]
    ax.plot(
        [c[names[j1]] for c in cands],
        [c[names[0]] for c in cands],
        "o",
        mfc="none",
        mec="w",
        ms=7,
        label="validated candidates",
    )
    best = result.best.design
    ax.plot(best[names[j1]], best[names[0]], "r*", ms=14, label="optimum (report resolution)")
    for row in paper_designs(problem.name, phys.curve.name):
        if set(names) <= set(row.design):
            ax.plot(
                row.design[names[j1]],
                row.design[names[0]],
                "X",
                color="orange",
                ms=10,
                mec="k",
                label=f"paper: {row.label}",
            )
    ax.set_xlabel(names[j1])
    ax.set_ylabel(names[0])
    feas = "" if result.feasible else " - INFEASIBLE"
    ax.set_title(f"{problem.name} on {phys.curve.name}: {len(axes[0])}^{len(axes)} grid{feas}", fontsize=10)
    ax.legend(fontsize=7, loc="best")
    from uavrl.reporting.plots import save_figure

    save_figure(fig, path)
    plt.close(fig)


MAY_CHANGE = ("limits", "scan.batch", "scan.validate", "coverage", "figures")
"""Keys a resumed scan may change (it restarts from scratch)."""
SECTIONS = (*SEARCH_SECTIONS, "scan")
"""The config groups ``prepare`` validates with their settings classes (``Entry.sections``)."""
