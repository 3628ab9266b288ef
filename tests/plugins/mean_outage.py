"""A test problem for the extension tests: minimise the mean coverage outage of the cell.

objective = 100 (1 - mean P_c) in %, the mean over the grid points of the cell (0 % when every point
is always covered). Ties (e.g. several designs with full coverage) go to the lower average power.
``problem.power_cap`` (W, optional) makes designs above it infeasible; the reward then adds
``lambda_p`` % per W above the cap.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from uavrl.physics import Evaluation
from uavrl.problems import Problem, ProblemConfig, Scores, register_problem
from uavrl.core.settings import setting


@dataclass(frozen=True)
class MeanOutageConfig(ProblemConfig):
    power_cap: float | None = setting(
        None, doc="designs with a higher average power are infeasible (null: none)", unit="W", gt=0.0, optional=True
    )
    lambda_p: float = setting(1.0, doc="reward penalty per W above power_cap", unit="%/W", ge=0.0)


@register_problem
class MinMeanOutage(Problem):
    """Minimise 100 (1 - mean P_c), optionally subject to an average-power cap."""

    kind = "min_mean_outage"
    unit = "%"
    Config = MeanOutageConfig
    score_keys = (*Problem.score_keys, "coverage_mean")

    def objective(self, ev: Evaluation) -> Tensor:
        return 100.0 * (1.0 - ev.cov.coverage_mean.to(torch.float64))

    def feasible(self, ev: Evaluation) -> Tensor:
        cap = self.config.power_cap
        if cap is None:
            return super().feasible(ev)
        return ev.avg_power_w <= cap

    def score(self, ev: Evaluation) -> Scores:
        return {**super().score(ev), "coverage_mean": ev.cov.coverage_mean.to(torch.float64)}

    def tie_break(self, scores: Scores) -> Tensor:
        return scores["avg_power_w"]

    def reward_objective(self, scores: Scores) -> Tensor:
        cap = self.config.power_cap
        if cap is None:
            return scores["objective"]
        return scores["objective"] + self.config.lambda_p * (scores["avg_power_w"] - cap).clamp(min=0.0)

    def describe(self) -> dict[str, object]:
        return {**super().describe(), "power_cap_w": self.config.power_cap, "lambda_p": self.config.lambda_p}
