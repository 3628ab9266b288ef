"""COMPARE.md (the headline table, each case's solvers) and the convergence figures."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any


from uavrl.reporting.results import design_text
from uavrl.reporting.records import SolverResult, TracePoint
from uavrl.compare.settings import BEST_KNOWN, CERTIFIED
from uavrl.compare.folder import assemble_command
from uavrl.compare.statistics import FEW_SEEDS, _fmt, problem_class, spread_text

SPREAD_HEAD = f"min / median / max over seeds, or with ≥ {FEW_SEEDS} seeds IQM [95 % bootstrap CI]"


def headline_cell(case: dict[str, Any], s: dict[str, Any]) -> str:
    """One cell of the headline table: the gap to the ground truth (mean over seeds) and feasibility."""
    t = case["truth"]
    if not t["feasible"]:
        return f"least T_max {spread_text(s['tmax_worst_s_spread'])} s ({s['feasible']}/{s['n']} feasible)"
    if "gap_mean" not in s:
        return f"0/{s['n']} feasible"
    gap = problem_class(t["problem"]).format_gap(s["gap_mean"])
    return gap + ("" if s["feasible"] == s["n"] else f" ({s['feasible']}/{s['n']} feasible)")


def markdown(report: dict[str, Any]) -> tuple[str, str]:
    st = report["settings"]
    solvers = st["solvers"]
    head = ["| case | ground truth | " + " | ".join(solvers) + " |", "|---|---|" + "---|" * len(solvers)]
    for name, case in report["cases"].items():
        t = case["truth"]
        gt = (
            f"{_fmt(t['objective'], 6)} {t['unit']}"
            if t["feasible"]
            else f"infeasible (least T_max {_fmt(t['tmax_worst_s'])} s)"
        )
        gt += {BEST_KNOWN: " (best known)", CERTIFIED: " (certified)"}.get(t.get("kind"), "")
        cells = [headline_cell(case, case["solvers"][s]) if s in case["solvers"] else "not run" for s in solvers]
        head.append(f"| {name} | {gt} | " + " | ".join(cells) + " |")
    headline = "\n".join(head)
    lines = [
        f"# Solver comparison ({st['name']})",
        "",
        f"Budget: {st['budget']} objective evaluations per job (training resolution; every evaluation counts), "
        f"{st['seeds']} seeds per solver and case. Objectives at the report resolution. Gap: energy problems in % of "
        f"the ground truth's average power, outage problems in s of worst T_max. 'Reached': the best-so-far at the "
        f"training resolution came within {st['within']:.0%} of the ground truth (energy) or to its worst T_max "
        "(outage).",
        "",
        "Command: `python -m uavrl.compare"
        + ("" if st["name"] == "default" else f" compare={st['name']}")
        + f"` (regenerate the report alone: `{assemble_command(st)}`)",
        "",
        "## Gap to the ground truth (mean over seeds)",
        "",
        headline,
        "",
    ]
    for name, case in report["cases"].items():
        t = case["truth"]
        unit = t["unit"]
        lines += [
            f"## {name}: {t['problem']['name']} on {t['curve']}",
            "",
            truth_line(name, t),
            "",
            f"| solver | seeds | best ({unit}; {SPREAD_HEAD}) | gap | greedy final ({unit}) | feasible | reached | "
            "evaluations to target (median) | seconds to target (median) | wall s per run |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for s, v in case["solvers"].items():
            best = spread_text(v.get("objective_spread"), 6)
            gap = headline_cell(case, v)
            greedy = spread_text(v.get("greedy_spread"), 6)
            reached = f"{v['reached']}/{v['n']}" if "reached" in v else "-"
            lines.append(
                f"| {s} | {v['n']} | {best} | {gap} | {greedy} | {v['feasible']}/{v['n']} | {reached} | "
                f"{_fmt(v.get('evals_to_target_median'))} | {_fmt(v.get('seconds_to_target_median'), 3)} | "
                f"{v['wall_time_s_mean']:.1f} |"
            )
        lines.append("")
    beaten = report.get("beats_truth", [])
    lines += ["## Where a solver beat the ground truth", ""]
    if beaten:
        lines += [
            "The ground truth is the best design the scan knows; these seeds found better ones (report "
            "resolution; the best of each solver shown):",
            "",
            "| case | solver | seeds | objective | better by | design |",
            "|---|---|---|---|---|---|",
        ]
        groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
        for b in beaten:
            groups.setdefault((b["case"], b["solver"]), []).append(b)
        for (case, solver), bs in groups.items():
            b = min(bs, key=lambda x: x["by"])
            design = ", ".join(f"{k}={v:.6g}" for k, v in b["design"].items())
            by = f"{-b['by']:.3g} {b['unit']}" + (
                " (feasible where the ground truth is not)"
                if b["feasible"] and not report["cases"][case]["truth"]["feasible"]
                else ""
            )
            seeds = ", ".join(str(x["seed"]) for x in bs)
            lines.append(f"| {case} | {solver} | {seeds} | {_fmt(b['objective'], 8)} | {by} | {design} |")
    else:
        lines.append("None: no seed of any solver found a design better than the ground truth.")
    known = [n for n, case in report["cases"].items() if case["truth"].get("kind") == BEST_KNOWN]
    if known:
        lines += ["", f"({', '.join(known)}: the best known is the best of these runs, so none beats it.)"]
    lines.append("")
    if report["missing"]:
        lines += ["## Missing jobs", "", ", ".join(report["missing"]), ""]
    return "\n".join(lines) + "\n", headline


def truth_line(name: str, t: dict[str, Any]) -> str:
    """The ground truth of case ``name`` in words, with the bounds beside it (:func:`bounds_of`)."""
    design = design_text(t["design"], ".5g", "compare.json")
    state = "feasible" if t["feasible"] else "INFEASIBLE"
    if t.get("kind") == CERTIFIED:
        head = (
            f"Ground truth: the certified optimum ({t['known_from']}; validated at the report resolution): "
            f"{_fmt(t['objective'], 6)} {t['unit']} at {design} ({state})."
        )
    elif t.get("kind") == BEST_KNOWN:
        head = (
            f"Best known (no grid at this dimension: the best validated design of every solver and seed, "
            f"{t['known_from']}; not a proven optimum, every gap is measured from it): "
            f"{_fmt(t['objective'], 6)} {t['unit']} at {design} ({state})."
        )
    else:
        head = (
            f"Ground truth: {_fmt(t['objective'], 6)} {t['unit']} at {design} ({state}; "
            f"{t['evaluations']} evaluations, {t['wall_time_s']:.1f} s)."
        )
    b = t.get("bounds") or {}
    bound = []
    if b.get("gap_to_floor_w") is not None:
        bound.append(
            f"its power {_fmt(t['avg_power_w'], 6)} W is {_fmt(b['gap_to_floor_w'], 4)} W "
            f"({_fmt(b['gap_to_floor_pct'], 3)} %) above the level-flight floor "
            f"{_fmt(b['level_flight_min_power_w'], 6)} W"
        )
    if b.get("covering"):
        bound.append(b["covering"])
    return head + (f" Bounds: {'; '.join(bound)}." if bound else "") + f" ![convergence](convergence_{name}.png)"


def plot_convergence(path: Path, case: str, truth: SolverResult, runs: dict[str, list[SolverResult]]) -> None:
    """Best so far against evaluations and against seconds for every solver (median over seeds as a
    line, the range over seeds shaded), measured against the ground truth at the training
    resolution (where the traces are): the relative gap in % for energy problems (log scale), the
    excess worst T_max in s for outage problems, and for an infeasible constrained problem the least
    worst T_max reached (the ground truth's least as a line)."""
    name = BEST_KNOWN if truth.extra.get("truth_kind") == BEST_KNOWN else "ground truth"
    import numpy as np

    from uavrl.reporting.plots import log_if_wide, plt, save_figure

    problem = problem_class(truth.problem)
    feasible = truth.feasible
    gt = truth.best.search_objective
    gt_least = None if truth.least_tmax is None else truth.least_tmax.tmax_worst_s

    def y_of(point: TracePoint) -> float:
        if not feasible:
            return point.least_tmax_s if math.isfinite(point.least_tmax_s) else np.nan
        if not point.feasible:
            return np.nan
        gap = problem.gap(point.objective, gt)
        return max(gap, 1e-4) if problem.relative_gap else gap

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.4), constrained_layout=True)
    for ax, col, label in ((axes[0], 0, "objective evaluations"), (axes[1], 1, "wall time [s]")):
        drawn, shown = False, []  # shown: every value drawn (medians and ranges)
        for solver, rs in runs.items():
            curves = [
                np.array([[(p.evaluations, p.wall_s)[col], y_of(p)] for p in r.trace], dtype=float)
                for r in rs
                if r.trace
            ]
            if not curves:
                continue
            xs = np.linspace(0, max(c[-1, 0] for c in curves), 300)
            ys = np.full((len(curves), xs.size), np.nan)
            for k, c in enumerate(curves):  # step curves: the best so far holds until the next improvement
                idx = np.searchsorted(c[:, 0], xs, side="right") - 1
                ys[k] = np.where(idx >= 0, c[np.clip(idx, 0, None), 1], np.nan)
            # drawn from where every seed has a first design: the median of best-so-far curves then
            # never rises (before that, a seed starting later with a worse design would lift it)
            ys[:, xs < max(c[0, 0] for c in curves)] = np.nan
            if not np.isfinite(ys).any():
                continue
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns before a seed's first point
                med, lo, hi = np.nanmedian(ys, 0), np.nanmin(ys, 0), np.nanmax(ys, 0)
            (line,) = ax.step(xs, med, where="post", lw=1.4, label=solver)
            ax.fill_between(xs, lo, hi, step="post", alpha=0.12, color=line.get_color())
            drawn, shown = True, [*shown, lo, hi]
        ax.set_xlabel(label)
        if not feasible:
            if gt_least is not None:
                ax.axhline(gt_least, color="k", ls="--", lw=1, label=f"{name} (least)")
            ax.set_ylabel("least worst T_max so far [s]")
            log_if_wide(ax, np.concatenate([*shown, [gt_least if gt_least is not None else np.nan]]))
        elif problem.relative_gap:
            ax.set_yscale("log")
            ax.axhline(1.0, color="k", ls=":", lw=1, label=f"1 % of the {name}")
            ax.set_ylabel(f"gap to the {name} [%] (floor 1e-4 %)")
        else:
            ax.axhline(0.0, color="k", ls="--", lw=1, label=name)
            ax.set_ylabel(f"objective - {name} [{problem.unit}]")
        if drawn:
            ax.legend(fontsize=7, ncol=2)
    title = f"{case}: {truth.problem_name} on {truth.curve} (training resolution)"
    fig.suptitle(title + ("" if feasible else ": infeasible, progress towards the cap"))
    save_figure(fig, path)
    plt.close(fig)
