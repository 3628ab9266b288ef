"""The paper's problems P1-P4 (eq. 11-23) as three classes.

* :class:`MinPower` (``min_power``): P1 (spiral) and P2 (oval), minimise the average power in W
  (the paper's tables report E / tau; reward eq. 20).
* :class:`MinOutage` (``min_outage``): P3a (spiral) and P3b (oval), minimise the worst T_max in s
  over the cell (reward eq. 21); ties broken by the average power (``problem.tie_break``).
* :class:`MinPowerOutageCap` (``min_power_outage_cap``): P4, minimise the average power subject to
  T_max <= T_th at every grid point (eq. 19); the reward penalises each point over the cap by
  lambda_c W (eq. 22-23). Designs that break the cap are never reported as optima: they are ordered
  after every feasible design, among themselves by their worst T_max.

Every problem runs with either curve; ``conf/problem/*.yaml`` pick the paper's pairs by default.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from uavrl.core.lazy import lazy_import
from uavrl.physics import Evaluation
from uavrl.problems.base import (
    Problem,
    ProblemConfig,
    Scores,
    nan_as_inf,
    register_problem,
)
from uavrl.core.settings import setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

CAP_SLACK_S = 1e-9
"""T_max <= T_th is tested with this slack in s (T_max is a multiple of the sample step)."""


@register_problem
class MinPower(Problem):
    """P1 / P2: minimise the average propulsion power."""

    kind = "min_power"
    unit = "W"
    relative_gap = True

    def objective(self, ev: Evaluation) -> Tensor:
        return ev.avg_power_w


@dataclass(frozen=True)
class OutageConfig(ProblemConfig):
    tie_break: bool = setting(
        True,
        doc="among designs with the same worst T_max (to one coverage.dt) the one with the least average power wins",
    )


@register_problem
class MinOutage(Problem):
    """P3a / P3b: minimise the worst T_max over the cell."""

    kind = "min_outage"
    unit = "s"
    Config = OutageConfig

    def objective(self, ev: Evaluation) -> Tensor:
        return ev.cov.tmax_worst

    def tie_break(self, scores: Scores) -> Tensor:
        if self.config.tie_break:
            return scores["avg_power_w"]
        return super().tie_break(scores)


@dataclass(frozen=True)
class OutageCapConfig(ProblemConfig):
    t_th: float = setting(1.0, doc="cap on every grid point's T_max", unit="s", ge=0.0)
    lambda_c: float = setting(1.0, doc="reward penalty per grid point over the cap (eq. 23)", unit="W", ge=0.0)


@register_problem
class MinPowerOutageCap(Problem):
    """P4: minimise the average power subject to T_max <= T_th at every grid point."""

    kind = "min_power_outage_cap"
    unit = "W"
    relative_gap = True
    Config = OutageCapConfig
    score_keys = (*Problem.score_keys, "violations")

    def objective(self, ev: Evaluation) -> Tensor:
        return ev.avg_power_w

    def violations(self, ev: Evaluation) -> Tensor:
        """Number of grid points with T_max > T_th, (B,)."""
        return (ev.cov.tmax > self.config.t_th + CAP_SLACK_S).sum(-1).to(torch.float64)

    def feasible(self, ev: Evaluation) -> Tensor:
        return ev.cov.tmax_worst <= self.config.t_th + CAP_SLACK_S

    def score(self, ev: Evaluation) -> Scores:
        return {**super().score(ev), "violations": self.violations(ev)}

    def order(self, scores: Scores) -> list[Tensor]:
        # infeasible designs after all feasible ones, and among themselves closest to the cap first
        infeasible, power, _ = super().order(scores)
        tmax = nan_as_inf(scores["tmax_worst_s"])
        return [infeasible, torch.where(infeasible > 0, tmax, power), power]

    def ranked_on(self, feasible: bool) -> tuple[str, str]:
        """Designs under the cap rank on their average power (W), those over it on their worst T_max (s)."""
        return ("objective", self.unit) if feasible else ("worst T_max", "s")

    def best_words(self, scores: dict[str, Any]) -> str:
        """Before any design meets the cap, the best is the one closest to it: its worst T_max (s),
        the number the summary line reports as the least reached while searching."""
        if bool(scores["feasible"]):
            return super().best_words(scores)
        return (
            f"none under the cap yet: least worst T_max {float(scores['tmax_worst_s']):.4g} s "
            f"(T_th {self.config.t_th:g} s)"
        )

    MARGINS_S: tuple[float, ...] = (0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
    """Margins in s below the cap at which the cheapest design of the front is also validated."""

    def robust_candidates(self, front: list[Any], keep: int) -> list[Any]:
        """The ``keep`` cheapest front designs under the cap, the cheapest with worst T_max <= T_th - m
        for each margin m of :data:`MARGINS_S`, and the two just over the cap: a design just under
        the cap at the training resolution may break it at the report resolution, one with a margin
        less likely, and one just over it may meet it."""
        under = [c for c in front if c.scores["tmax_worst_s"] <= self.config.t_th + CAP_SLACK_S]
        over = [c for c in front if c.scores["tmax_worst_s"] > self.config.t_th + CAP_SLACK_S]
        out = under[-keep:][::-1]  # the front's power falls as T_max rises: the last are the cheapest
        for m in self.MARGINS_S:
            ok = [c for c in under if c.scores["tmax_worst_s"] <= self.config.t_th - m + CAP_SLACK_S]
            if ok and ok[-1] not in out:
                out.append(ok[-1])
        # the cheapest designs just over the cap: at another resolution they may meet it, and the
        # feasible designs next to them are the cheapest there
        return out + over[:2]

    def reward_objective(self, scores: Scores) -> Tensor:
        """Eq. (22)-(23): power + lambda_c x (grid points over the cap) (+ the flight penalty)."""
        return super().reward_objective(scores) + self.config.lambda_c * scores["violations"]

    def describe(self) -> dict[str, object]:
        return {**super().describe(), "t_th_s": self.config.t_th, "lambda_c_w": self.config.lambda_c}
