"""The ground truth: a coarse grid over the box, local refinement, validation at the report resolution.

1. **Coarse grid**: ``scan.n`` points per parameter over ``curve.box`` (only designs of the family's
   feasible set, e.g. a <= b), scored at the training resolution (``env.grid_n``, ``env.dt``).
2. **Refinement** around the ``scan.refine_top`` best *separate* coarse points (no two within one
   grid cell of each other) under the problem's order, and as many more by the penalised number
   the reward uses (for a capped problem these are the cheap designs just over the cap, next to the
   cheapest feasible ones; for the others they are mostly the same points): ``zoom`` evaluates a ``scan.zoom_n``-point grid per parameter over the
   +-1 cell around the point, re-centres on the best and shrinks, ``scan.zoom_levels`` times;
   ``local`` runs SciPy's bounded Powell method with ``scan.local_evals`` evaluations per point.
3. **Validation**: the ``scan.validate`` best distinct designs seen (and, for a capped problem, the
   cheapest designs of the energy-outage front below the cap) are re-evaluated at the report
   resolution (``coverage.*``) and ordered by the problem's rules there (feasible first, then the
   objective, then the tie-break).
4. **Polish**: nested zoomed grids at the report resolution around the ``scan.polish_top`` best
   validated designs (``scan.polish_levels`` of them, ``scan.zoom_n`` points a parameter): where the
   training resolution misjudges a design (a cap met there but broken at the report resolution),
   the optimum is looked for where it is judged. The optimum is the best at the report resolution.

Everything goes through one score function ``(M, D) -> scores`` and a
:class:`~uavrl.problems.BestTracker`, so the tests can plant an optimum in a synthetic objective.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from uavrl.core.errors import ConfigError
from uavrl.core.lazy import lazy_import
from uavrl.problems import BestTracker, Problem, Scores, rank
from uavrl.problems.base import nan_as_inf
from uavrl.core.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

ScoreFn = Callable[["Tensor"], Scores]
Progress = Callable[[int], None]
"""Told, after each step of a search, the most evaluations still to come (0 when it is done): a
progress bar's total is the evaluations so far plus this, the work the search will really do."""


@dataclass(frozen=True)
class ScanSettings(Settings):
    """``scan.*``: how the ground truth is searched."""

    section = "scan"

    n: int = setting(41, doc="coarse grid points per parameter", ge=2, le=100_000, integer=True)
    refine: str = setting(
        "zoom", doc="zoom (nested grids) | local (SciPy Powell, bounded) | none", choices=("zoom", "local", "none")
    )
    refine_top: int = setting(4, doc="separate coarse optima refined", ge=1, le=1000, integer=True)
    zoom_n: int = setting(
        9, doc="zoom: grid points per parameter of each zoomed grid (odd keeps the centre)", ge=3, le=1001, integer=True
    )
    zoom_levels: int = setting(3, doc="zoom: nested grids per refined point", ge=1, le=50, integer=True)
    local_evals: int = setting(200, doc="local: evaluations per refined point", ge=10, le=1_000_000, integer=True)
    validate: int = setting(
        32, doc="best distinct designs re-evaluated at the report resolution", ge=1, le=10_000, integer=True
    )
    polish_top: int = setting(
        2, doc="best validated designs polished at the report resolution (0: none)", ge=0, le=1000, integer=True
    )
    polish_levels: int = setting(3, doc="nested zoomed grids of each polish", ge=1, le=50, integer=True)
    batch: int = setting(
        256, doc="designs per physics call (lowered to what limits.memory_gib allows)", ge=1, le=1_000_000, integer=True
    )

    def check(self) -> None:
        if self.refine_top > self.validate:
            raise ConfigError(
                f"scan.refine_top={self.refine_top} exceeds scan.validate={self.validate}: every "
                "refined point should be validated"
            )

    def polish_evaluations(self, dim: int) -> int:
        """Report-resolution evaluations the polish spends at most (two seeds per ``polish_top``)."""
        return 2 * self.polish_top * self.polish_levels * self.zoom_n**dim

    def refine_evaluations(self, dim: int) -> int:
        """Evaluations the refinement spends at most."""
        if self.refine == "none":
            return 0
        per = self.zoom_n**dim * self.zoom_levels if self.refine == "zoom" else self.local_evals
        return 2 * self.refine_top * per


def grid_axes(box: Tensor, n: int) -> list[Tensor]:
    """``n`` evenly spaced values per parameter over ``box`` (2, D)."""
    return [torch.linspace(float(box[0, j]), float(box[1, j]), n, dtype=torch.float64) for j in range(box.shape[1])]


def grid(axes: list[Tensor]) -> Tensor:
    """Every combination of the axes' values, (prod n_j, D), the last parameter fastest."""
    mesh = torch.meshgrid(*axes, indexing="ij")
    return torch.stack([m.reshape(-1) for m in mesh], -1)


def evaluate_grid(
    score: ScoreFn, tracker: BestTracker, params: Tensor, feasible: Tensor, batch: int, progress: Progress | None = None
) -> Scores:
    """Score the feasible rows of ``params`` in batches; returns every row's scores (rows outside the
    feasible set: infinite objective, not feasible). ``progress(left)`` after each batch: the rows
    still to score."""
    rows = torch.nonzero(feasible).reshape(-1)
    out: Scores = {}
    for i in range(0, rows.numel(), batch):
        idx = rows[i : i + batch]
        s = score(params[idx])
        tracker.update(params[idx], s)
        for k, v in s.items():
            if k not in out:
                fill = False if v.dtype == torch.bool else math.inf
                out[k] = torch.full((params.shape[0],), fill, dtype=v.dtype)
            out[k][idx] = v
        if progress is not None:
            progress(rows.numel() - i - idx.numel())
    return out


def separate_best(
    problem: Problem,
    params: Tensor,
    scores: Scores,
    cell: Tensor,
    count: int,
    chosen: list[Tensor] | None = None,
    penalised: bool = False,
) -> list[Tensor]:
    """The best ``count`` designs of a grid no two of which (nor any already ``chosen``) lie within
    one ``cell`` (per parameter): best under the problem's order, or (``penalised``) by the number
    the reward penalises, which ranks a capped problem's nearly feasible cheap designs first."""
    chosen = list(chosen or [])
    order = (
        torch.argsort(nan_as_inf(problem.reward_objective(scores)), stable=True) if penalised else rank(problem, scores)
    )
    added = 0
    for i in order.tolist():
        if not math.isfinite(float(scores["objective"][i])):
            break
        p = params[i]
        if all(bool(((p - q).abs() > cell * (1 + 1e-9)).any()) for q in chosen):
            chosen.append(p)
            added += 1
        if added == count:
            break
    return chosen


def zoom(
    score: ScoreFn,
    tracker: BestTracker,
    project: Callable[[Tensor], Tensor],
    box: Tensor,
    centre: Tensor,
    half: Tensor,
    n: int,
    levels: int,
    progress: Progress | None = None,
) -> None:
    """Nested ``n``-point grids over ``centre +- half``, each re-centred on the best so far of its grid;
    ``progress(left)`` after each: at most ``n``^D points for each level still to come (fewer where
    the box clips a grid or the projection merges its points)."""
    problem = tracker.problem
    for level in range(levels):
        lo = torch.maximum(centre - half, box[0])
        hi = torch.minimum(centre + half, box[1])
        pts = project(
            grid([torch.linspace(float(lo[j]), float(hi[j]), n, dtype=torch.float64) for j in range(centre.numel())])
        )
        pts = torch.unique(pts, dim=0)
        s = score(pts)
        tracker.update(pts, s)
        centre = pts[int(rank(problem, s)[0])]
        half = 2.0 * half / (n - 1)
        if progress is not None:
            progress((levels - level - 1) * n ** centre.numel())


def local(
    score: ScoreFn, tracker: BestTracker, project: Callable[[Tensor], Tensor], box: Tensor, start: Tensor, evals: int
) -> None:
    """SciPy's bounded Powell method from ``start`` on the objective (normalised coordinates)."""
    import numpy as np
    from scipy.optimize import minimize

    lo, hi = box[0], box[1]
    left = [evals]

    def f(x: np.ndarray) -> float:
        if left[0] <= 0:
            raise StopIteration
        left[0] -= 1
        p = project((lo + (hi - lo) * torch.as_tensor(x, dtype=torch.float64)).reshape(1, -1))
        s = score(p)
        tracker.update(p, s)
        infeasible, primary, tie = (float(k[0]) for k in tracker.problem.order(s))
        if not math.isfinite(primary):
            return 1e300
        return primary + 1e-9 * tie + (1e12 if infeasible else 0.0)  # the problem's order as one number

    x0 = ((start - lo) / (hi - lo)).numpy()
    try:
        minimize(f, x0, method="Powell", bounds=[(0.0, 1.0)] * x0.size, options={"maxfev": evals, "xtol": 1e-6})
    except StopIteration:
        pass


def search(
    score: ScoreFn,
    tracker: BestTracker,
    project: Callable[[Tensor], Tensor],
    feasible: Callable[[Tensor], Tensor],
    box: Tensor,
    s: ScanSettings,
    progress: Progress | None = None,
) -> tuple[list[Tensor], Tensor]:
    """Coarse grid, then refinement; returns the axes and the coarse objective on the grid (inf
    outside the family's feasible set). ``progress(left)`` (:data:`Progress`) after every batch of
    the grid and every refinement step; its last call says 0."""
    tell = progress or (lambda left: None)
    axes = grid_axes(box, s.n)
    params = grid(axes)
    dim = params.shape[1]
    most = s.refine_evaluations(dim)  # the refinement, before its seeds are known
    scores = evaluate_grid(score, tracker, params, feasible(params), s.batch, lambda left: tell(left + most))
    if not scores:
        raise ConfigError("scan: no design of the coarse grid lies in the family's feasible set; widen curve.box")
    if s.refine != "none":
        cell = (box[1] - box[0]) / (s.n - 1)
        seeds = separate_best(tracker.problem, params, scores, cell, s.refine_top)
        seeds = separate_best(tracker.problem, params, scores, cell, s.refine_top, chosen=seeds, penalised=True)
        per = s.zoom_n**dim * s.zoom_levels if s.refine == "zoom" else s.local_evals  # at most, per seed
        for k, centre in enumerate(seeds):
            later = (len(seeds) - k - 1) * per
            if s.refine == "zoom":
                zoom(
                    score,
                    tracker,
                    project,
                    box,
                    centre,
                    cell,
                    s.zoom_n,
                    s.zoom_levels,
                    lambda left, later=later: tell(left + later),
                )
            else:
                local(score, tracker, project, box, centre, s.local_evals)
            tell(later)
    tell(0)
    objective = nan_as_inf(scores["objective"])
    return axes, objective.reshape(*[a.numel() for a in axes])
