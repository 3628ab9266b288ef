"""The one objective function every solver calls: designs (M, D) -> the problem's scores, batched.

:class:`Objective` scores designs at the search resolution (``env.grid_n``, ``env.dt``) through
:func:`~uavrl.physics.evaluate_designs`, in chunks that fit the memory limit; the environment and the
optimisers both use it, so an evaluation is the same thing for TD3, CMA-ES or a grid: one design
scored once. :class:`Budget` adds the accounting of a budgeted solver: every design counts, the
tracker sees each in order, and the budget is never exceeded (a batch larger than what is left is
cut, and :class:`BudgetSpent` ends the search).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

from uavrl.envs.env_settings import EnvSettings
from uavrl.configuration.experiment import Physics
from uavrl.core.lazy import lazy_import
from uavrl.physics import CoverageSpec, evaluate_designs
from uavrl.physics.coverage import check_resolution
from uavrl.problems import BestTracker, Problem, Scores

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor


TRAINING_NAMES = {"coverage.dt": "env.dt", "coverage.grid_n": "env.grid_n"}
"""The settings behind a :func:`search_spec`'s step and grid, as a refusal names them."""


def search_spec(phys: Physics, env: EnvSettings) -> CoverageSpec:
    """The coverage resolution solvers search at: the report spec with ``env.grid_n`` and ``env.dt``."""
    spec = dataclasses.replace(phys.coverage, grid_n=env.grid_n, dt=env.dt)
    check_resolution(phys.curve, spec, section="env", params=phys.extremes())
    return spec


@dataclass
class Objective:
    """Scores of designs at one resolution; ``chunk`` designs per physics call at most."""

    phys: Physics
    problem: Problem
    spec: CoverageSpec
    chunk: int = 64

    def __call__(self, params: Tensor) -> Scores:
        """Scores (each (M,)) of designs ``params`` (M, D) in physical units, already in the box."""
        params = torch.as_tensor(params, dtype=torch.float64).reshape(-1, self.phys.curve.dim)
        parts = []
        for i in range(0, params.shape[0], self.chunk):
            ev = evaluate_designs(
                self.phys.curve,
                params[i : i + self.chunk],
                self.phys.energy,
                self.spec,
                self.phys.device,
                self.phys.flight,
            )
            parts.append(self.problem.score(ev))
        if not parts:
            return {
                k: torch.empty(0, dtype=torch.bool if k == "feasible" else torch.float64)
                for k in ("feasible", *self.problem.score_keys)
            }
        return {k: torch.cat([p[k] for p in parts]) for k in parts[0]}

    def project(self, params: Tensor) -> Tensor:
        """Clamp the searched parameters of designs (M, D) into ``curve.box`` and move the designs
        onto the family's feasible set (e.g. a <= b) by those only (:meth:`SearchSpace.project`)."""
        return self.phys.space.project(params)


class BudgetSpent(Exception):
    """The solver's budget of evaluations is used up."""


@dataclass
class Budget:
    """A budget of ``limit`` evaluations of ``objective``, recorded by ``tracker``."""

    objective: Objective
    tracker: BestTracker
    limit: int

    @property
    def left(self) -> int:
        return self.limit - self.tracker.evaluations

    def __call__(self, params: Tensor) -> Scores:
        """Project and score designs; only the first :attr:`left` are evaluated, the rest get an
        infinite objective. Raises :class:`BudgetSpent` when nothing is left before the call."""
        params = self.objective.project(
            torch.as_tensor(params, dtype=torch.float64).reshape(-1, self.objective.phys.curve.dim)
        )
        if self.left <= 0:
            raise BudgetSpent
        n = min(self.left, params.shape[0])
        scores = self.objective(params[:n])
        self.tracker.update(params[:n], scores)
        if n == params.shape[0]:
            return scores
        pad = params.shape[0] - n
        return {
            k: torch.cat(
                [
                    v,
                    torch.zeros(pad, dtype=torch.bool)
                    if v.dtype == torch.bool
                    else torch.full((pad,), float("inf"), dtype=v.dtype),
                ]
            )
            for k, v in scores.items()
        }
