"""A problem posed to an entry point that searches none (``uavrl.evaluate``, ``uavrl.frontier``):
``problem=<name>`` or a case's (``case=<name>``, conf/case/), built through the problem registry, and
its verdict on evaluated designs as the problem itself scores and orders them
(:meth:`uavrl.problems.Problem.score`, :meth:`~uavrl.problems.Problem.order`): no problem's name is
read here, so a plugin's problem is judged the same way."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig

from uavrl.configuration.experiment import CaseSettings, CurveConfig, build_problem
from uavrl.core.lazy import lazy_import
from uavrl.core.settings import setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from uavrl.problems import Problem, Scores


@dataclass(frozen=True)
class PosedConfig(CurveConfig):
    """... and, optionally, a problem posed on the family (``problem=``, or a case's: ``case=``),
    whose verdict an entry point that poses none itself reports beside its numbers."""

    problem: Any = None
    case: CaseSettings | None = setting(
        None, optional=True, doc="the case (case=<name>) the run's overrides come from; null: none"
    )


def posed_problem(cfg: DictConfig) -> Problem | None:
    """The problem ``cfg`` poses (``problem.*``, set by ``problem=`` or ``case=``), built through the
    problem registry; None where it poses none."""
    return None if cfg.get("problem") is None else build_problem(cfg)


def verdict(problem: Problem, scores: Scores, i: int, row: dict[str, Any]) -> dict[str, Any]:
    """Design ``i``'s verdict under ``problem``: its settings (``describe``), ``objective`` in
    ``objective_unit``, ``feasible`` and every other score the design's ``row`` does not hold already."""
    out: dict[str, Any] = dict(problem.describe())
    for k, v in scores.items():
        if k == "objective" or k == "feasible" or k not in row:
            out[k] = bool(v[i]) if v.dtype == torch.bool else float(v[i])
    return out


def verdict_line(problem: Problem, rows: list[dict[str, Any]], label: str) -> str:
    """What ``problem`` says of the evaluated designs (``rows``, each with its :func:`verdict`
    under ``problem``): how many are feasible and the best by the problem's order (its objective in
    its unit, its worst T_max in s and average power in W)."""
    from uavrl.problems import rank

    def score(r: dict[str, Any], k: str) -> Any:
        return r["problem"][k] if k in r["problem"] else r[k]

    keys = {*problem.score_keys, "feasible"}
    scores = {
        k: torch.tensor([score(r, k) for r in rows], dtype=torch.bool if k == "feasible" else torch.float64)
        for k in keys
    }
    best = int(rank(problem, scores)[0])
    r = rows[best]
    ok = int(scores["feasible"].sum())
    where = f" (row {best + 1})" if len(rows) > 1 else ""
    return (
        f"{label}problem {problem_words(problem)}: {ok} of {len(rows)} design(s) feasible; the best{where}: "
        f"objective {score(r, 'objective'):.6g} {problem.unit}, {'feasible' if score(r, 'feasible') else 'infeasible'}"
        f" (worst T_max {r['tmax_worst_s']:.6g} s, average power {r['avg_power_w']:.6g} W)"
    )


def problem_words(problem: Problem) -> str:
    """``P4 (min_power_outage_cap; t_th_s 5, lambda_c_w 1)``: the problem's name, kind and settings
    as :meth:`~uavrl.problems.Problem.describe` reports them."""
    d = problem.describe()
    rest = ", ".join(
        f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
        for k, v in d.items()
        if k not in ("name", "kind", "objective_unit")
    )
    return f"{problem.name} ({problem.kind}{'; ' + rest if rest else ''})"
