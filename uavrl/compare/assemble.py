"""Assembling a comparison from its folder: every job's result checked against its case's physics, then
compare.json, COMPARE.md and the figures."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any


from uavrl.configuration.config import compose
from uavrl.core.errors import ConfigError
from uavrl.shell.runs import RunFolder
from uavrl.reporting.records import SolverResult
from uavrl.compare.settings import CERTIFIED, CompareSettings
from uavrl.compare.truth import best_known
from uavrl.compare.statistics import beats_truth, bounds_of, summarise
from uavrl.compare.report import markdown, plot_convergence


# ---- assembling -------------------------------------------------------------------------------
def _load(path: Path, physics: Callable[[], tuple[float, float]]) -> SolverResult | None:
    """The job's ``result.json`` (None while the job has not finished), refused with one line naming
    the folder when it does not pass the result schema and the physics (``physics()``: the case's
    window in s and level-flight floor in W; :func:`uavrl.reporting.results.result_fault`)."""
    import json

    from uavrl.reporting.results import result_fault

    f = path / "result.json"
    if not f.is_file():
        return None
    result = None
    try:
        data = json.loads(f.read_text())
        why = result_fault(data, *physics())
        if why is None:
            result = SolverResult.from_json(data)
    except (OSError, ValueError) as e:
        why = f"is not readable JSON ({e})"
    except (KeyError, TypeError, IndexError, AttributeError) as e:  # what the schema check does not look at
        why = f"is not a solver's result ({type(e).__name__}: {e})"
    if why:
        raise ConfigError(
            f"job folder {path}: result.json {why}: remove that folder (the job is then reported "
            "missing, and a re-run of the comparison runs it again)"
        )
    return result


def case_physics(argv: list[str]) -> Callable[[str], tuple[float, float]]:
    """A case's coverage window (s) and level-flight floor (W) under the comparison's overrides
    ``argv``: what every job result of that case is checked against (composed once per case, when
    the first of its results is read)."""
    from functools import cache

    from uavrl.configuration.experiment import build_physics
    from uavrl.physics.coverage import window_length

    @cache
    def of(case: str) -> tuple[float, float]:
        phys = build_physics(compose("compare", [*argv, f"case={case}"]))
        return window_length(phys.curve, phys.coverage), phys.scenario.level_flight_min_power

    return of


def assemble(
    out: Path,
    c: CompareSettings,
    physics: Callable[[str], tuple[float, float]],
    kinds: dict[str, str] | None = None,
    certified: dict[str, SolverResult] | None = None,
) -> dict[str, Any]:
    """Read every job folder under ``out`` (each result checked against its case's ``physics``,
    :func:`case_physics`) and write COMPARE.md, compare.json and the plots. ``kinds``: each case's
    ``case.truth`` (missing: ``scan``); a ``best_known`` case's ground truth is :func:`best_known`
    of its runs, a ``certified`` case's is ``certified[case]`` (:func:`certified_truth`)."""
    kinds, certified = kinds or {}, certified or {}
    if not out.is_dir():
        raise ConfigError(f"compare.dir={str(out)!r}: no such folder (run the comparison first)")
    cases: dict[str, Any] = {}
    missing, plots = [], []
    for case in c.cases:
        known = kinds.get(case, "scan") == "best_known"
        truth = (
            certified.get(case)
            if kinds.get(case) == CERTIFIED
            else None
            if known
            else _load(out / "truth" / case, lambda case=case: physics(case))
        )
        if truth is None and not known:
            missing.append(f"truth/{case}")
            continue
        loaded = {}
        for solver in c.solvers:
            got = {
                s: _load(out / "jobs" / case / solver / f"s{s}", lambda case=case: physics(case))
                for s in range(c.seeds)
            }
            loaded[solver] = [r for r in got.values() if r is not None]
            missing += [f"jobs/{case}/{solver}/s{s}" for s, r in got.items() if r is None]
        if known:
            truth = best_known(loaded)
            if truth is None:
                continue
        solvers = {solver: summarise(truth, runs, c.within) for solver, runs in loaded.items() if runs}
        best = truth.best
        least = None if truth.least_tmax is None else truth.least_tmax.to_json()
        cases[case] = {
            "truth": {
                "objective": best.objective,
                "search_objective": best.search_objective,
                "feasible": truth.feasible,
                "design": truth.design,
                "unit": truth.objective_unit,
                "problem": truth.problem,
                "curve": truth.curve,
                "tmax_worst_s": best.tmax_worst_s,
                "avg_power_w": best.avg_power_w,
                "least_tmax": least,
                "evaluations": truth.evaluations,
                "wall_time_s": truth.wall_time_s,
                "kind": truth.extra.get("truth_kind", "scan"),
                "known_from": truth.extra.get("known_from"),
                "bounds": bounds_of(best),
            },
            "solvers": solvers,
        }
        plots.append((out / f"convergence_{case}.png", case, truth, loaded))
    if not cases:
        raise ConfigError(
            f"compare.dir={str(out)!r} holds no finished ground truth (nor a finished job of a "
            "best_known case): run the comparison first"
        )
    for args in plots:  # every result passed its check: only now is anything written
        plot_convergence(*args)
    report = {
        "settings": {
            "name": c.name,
            "budget": c.budget,
            "seeds": c.seeds,
            "within": c.within,
            "cases": list(c.cases),
            "solvers": list(c.solvers),
            "dir": str(out),
        },
        "missing": missing,
        "cases": cases,
    }
    report["beats_truth"] = beats_truth(report)
    md, headline = markdown(report)
    report["headline_markdown"] = headline
    RunFolder(out).write_json("compare.json", report)
    RunFolder(out).write_text("COMPARE.md", md)
    return report
