"""What the seeds of one solver on one case say: spreads suited to few seeds, how far from the ground
truth, which seeds beat it, the certified bounds beside a best design."""

from __future__ import annotations

import math
from typing import Any


from uavrl.core.errors import ConfigError
from uavrl.problems import PROBLEMS, Problem
from uavrl.reporting.records import DesignRecord, SolverResult
from uavrl.compare.settings import BEST_KNOWN


def _mean_ci(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % t-interval (0 for one value)."""
    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, 0.0
    from scipy.stats import t

    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    return mean, float(t.ppf(0.975, n - 1)) * sd / math.sqrt(n)


FEW_SEEDS = 5
"""Below this many seeds a spread is shown as min / median / max; from it on as the interquartile
mean with a 95 % percentile-bootstrap interval (Agarwal et al., "Deep reinforcement learning at the
edge of the statistical precipice", NeurIPS 2021: the statistics of rliable)."""
BOOTSTRAP = 2000
"""Resamples of the seeds for the interquartile mean's interval (a fixed generator: the report is reproducible)."""


def spread(values: list[float]) -> dict[str, float]:
    """Statistics that suit the number of seeds: ``min``, ``median``, ``max`` with fewer than
    :data:`FEW_SEEDS` values; with more, also ``iqm`` (the mean of the middle half, 25 % trimmed
    each side) and its 95 % percentile-bootstrap interval ``iqm_lo`` .. ``iqm_hi``."""
    import numpy as np

    x = np.sort(np.asarray(values, dtype=np.float64))
    out = {"min": float(x[0]), "median": float(np.median(x)), "max": float(x[-1])}
    if len(x) >= FEW_SEEDS:
        from scipy.stats import trim_mean

        rng = np.random.default_rng(0)
        boot = trim_mean(rng.choice(x, size=(BOOTSTRAP, len(x)), replace=True), 0.25, axis=1)
        out.update(
            iqm=float(trim_mean(x, 0.25)),
            iqm_lo=float(np.percentile(boot, 2.5)),
            iqm_hi=float(np.percentile(boot, 97.5)),
        )
    return out


def spread_text(s: dict[str, float] | None, digits: int = 4) -> str:
    """A :func:`spread` in words: ``101.2 / 101.5 / 103`` (min / median / max) or ``IQM 101.4 [101.2, 101.9]``."""
    if not s:
        return "-"
    if "iqm" in s:
        return f"IQM {_fmt(s['iqm'], digits)} [{_fmt(s['iqm_lo'], digits)}, {_fmt(s['iqm_hi'], digits)}]"
    if s["min"] == s["max"]:
        return _fmt(s["min"], digits)
    return f"{_fmt(s['min'], digits)} / {_fmt(s['median'], digits)} / {_fmt(s['max'], digits)}"


def _reach(result: SolverResult, target: float) -> tuple[float | None, float | None]:
    """Evaluations and seconds until the best-so-far (search resolution, feasible) reaches ``target``
    (None, None if it never does)."""
    for point in result.trace:
        if point.feasible and point.objective <= target:
            return float(point.evaluations), float(point.wall_s)
    return None, None


def _median(values: list[float | None]) -> float | None:
    """Median with None (never reached) counted as larger than everything; None if that is the median."""
    s = sorted(math.inf if v is None else v for v in values)
    n = len(s)
    m = s[n // 2] if n % 2 else 0.5 * (s[n // 2 - 1] + s[n // 2])
    return m if math.isfinite(m) else None


def problem_class(described: dict[str, Any]) -> type[Problem]:
    """The problem class of a ``result.json``'s ``problem`` (its ``kind``; plugins included): the
    comparison asks it for the gap, the target and what beats the ground truth."""
    from uavrl.core.plugins import load_plugins

    load_plugins()
    kind = described.get("kind") if isinstance(described, dict) else None
    if kind not in PROBLEMS:
        raise ConfigError(
            f"problem kind {kind!r} of {described.get('name') if isinstance(described, dict) else '?'} "
            f"is not registered (known: {', '.join(sorted(PROBLEMS))}): load its plugin (UAVRL_PLUGINS)"
        )
    return PROBLEMS[kind]


def summarise(truth: SolverResult, runs: list[SolverResult], within: float) -> dict[str, Any]:
    """The numbers of one (case, solver): per seed and aggregated."""
    problem = problem_class(truth.problem)
    gt_feasible = truth.feasible
    gt = truth.best.objective
    gt_search = truth.best.search_objective
    target = problem.target(gt_search, within)
    seeds = []
    for r in sorted(runs, key=lambda r: r.seed or 0):
        best = r.best
        row = {
            "seed": r.seed,
            "objective": best.objective,
            "feasible": bool(r.feasible),
            "tmax_worst_s": best.tmax_worst_s,
            "avg_power_w": best.avg_power_w,
            "evaluations": r.evaluations,
            "wall_time_s": r.wall_time_s,
            "design": r.design,
        }
        if gt_feasible:
            row["gap"] = problem.gap(best.objective, gt)
            row["evals_to_target"], row["seconds_to_target"] = _reach(r, target)
        if "greedy_final" in r.extra:
            row["greedy_objective"] = r.extra["greedy_final"]["objective"]
            row["greedy_feasible"] = bool(r.extra["greedy_final"]["feasible"])
        seeds.append(row)
    agg: dict[str, Any] = {"n": len(seeds), "feasible": sum(s["feasible"] for s in seeds)}
    feasible_objs = [s["objective"] for s in seeds if s["feasible"]] if gt_feasible else []
    if gt_feasible and feasible_objs:
        agg["objective_mean"], agg["objective_ci95"] = _mean_ci(feasible_objs)
        agg["objective_spread"] = spread(feasible_objs)
        gaps = [s["gap"] for s in seeds if s["feasible"]]
        agg["gap_mean"], agg["gap_ci95"] = _mean_ci(gaps)
        agg["reached"] = sum(s["evals_to_target"] is not None for s in seeds)
        agg["evals_to_target_median"] = _median([s["evals_to_target"] for s in seeds])
        agg["seconds_to_target_median"] = _median([s["seconds_to_target"] for s in seeds])
    agg["tmax_worst_s_mean"], agg["tmax_worst_s_ci95"] = _mean_ci([s["tmax_worst_s"] for s in seeds])
    agg["tmax_worst_s_spread"] = spread([s["tmax_worst_s"] for s in seeds])
    if seeds and "greedy_objective" in seeds[0]:
        greedy = [s["greedy_objective"] for s in seeds if s["greedy_feasible"]]
        if greedy:
            agg["greedy_mean"], agg["greedy_ci95"] = _mean_ci(greedy)
            agg["greedy_spread"] = spread(greedy)
        agg["greedy_feasible"] = sum(s["greedy_feasible"] for s in seeds)
    agg["wall_time_s_mean"] = sum(s["wall_time_s"] for s in seeds) / len(seeds)
    agg["evaluations_mean"] = sum(s["evaluations"] for s in seeds) / len(seeds)
    return {"seeds": seeds, **agg}


def beats_truth(report: dict[str, Any]) -> list[dict[str, Any]]:
    """Every seed whose validated best is better than the ground truth at the report resolution:
    feasible where the ground truth is not, a lower objective (by more than rounding:
    :meth:`Problem.beats`), or for an infeasible case a lower worst T_max. The ground truth is the best design the scan knows, not a proof: these say by how much."""
    out = []
    for name, case in report["cases"].items():
        t = case["truth"]
        if t.get("kind") == BEST_KNOWN:  # the best of these very runs: nothing beats it
            continue
        for solver, v in case["solvers"].items():
            for s in v["seeds"]:
                if t["feasible"]:
                    better = s["feasible"] and problem_class(t["problem"]).beats(s["objective"], t["objective"])
                    by = s["objective"] - t["objective"]
                else:
                    better = s["feasible"] or s["tmax_worst_s"] < t["tmax_worst_s"] - 1e-9
                    by = s["tmax_worst_s"] - t["tmax_worst_s"]
                if better:
                    out.append(
                        {
                            "case": name,
                            "solver": solver,
                            "seed": s["seed"],
                            "objective": s["objective"],
                            "feasible": s["feasible"],
                            "tmax_worst_s": s["tmax_worst_s"],
                            "by": by,
                            "unit": t["unit"] if t["feasible"] else "s",
                            "design": s["design"],
                        }
                    )
    return out


def bounds_of(best: DesignRecord) -> dict[str, Any]:
    """The certified bounds beside a ground truth (from its validated best): the gap to the
    level-flight floor (W and %) and the static covering bound's statement (where reported)."""
    num = best.numbers
    cover = num.get("covering_bound")
    return {
        "gap_to_floor_w": num.get("gap_to_floor_w"),
        "gap_to_floor_pct": num.get("gap_to_floor_pct"),
        "level_flight_min_power_w": num.get("level_flight_min_power_w"),
        "covering": cover.get("statement") if isinstance(cover, dict) else None,
    }


def _fmt(x: float | None, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}g}"
