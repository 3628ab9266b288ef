"""What every solver reports, in one schema: candidates validated at the report resolution.

A solver (TD3, DDPG, an optimiser, the ground-truth scan) searches at the training resolution and
keeps its best few distinct designs (:class:`~uavrl.problems.BestTracker`). :func:`validate`
re-evaluates them at the report resolution (``coverage.*``) and orders them by the problem's rules
there, so a constrained optimum counts only if it is feasible at the report resolution.
:func:`solver_result` assembles ``result.json``:

* ``best``: the validated best design's full report-resolution evaluation (power, worst T_max,
  coverage, ...), its ``objective`` and ``feasible``, and ``search_objective`` (its objective where
  the solver found it);
* ``feasible``: whether ``best`` meets the problem's constraints; for an infeasible constrained
  problem ``best`` is the design closest to feasibility (least worst T_max), never a penalised
  number dressed as an optimum, and ``least_tmax`` says the best worst T_max reached and where;
* ``searched``: the parameters the solver searched (``curve.search``); ``design`` holds every
  parameter, the unsearched ones at their ``curve.*`` values;
* ``on_box_edge``: the searched parameters of ``best`` that sit on an edge of ``curve.box`` (``low`` / ``high``),
  and ``box_edge_widenable``: whether widening the box there can help (not at the family's own limit,
  such as b <= rho, or where a rule such as a <= b stops the design);
* ``candidates``, ``evaluations`` (the budget's count), ``validation_evaluations``, ``wall_time_s``,
  ``trace`` (each improvement of the best: evaluations, seconds, objective, feasible, least worst
  T_max seen so far; at the training resolution), the two resolutions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any

from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import Physics
from uavrl.core.lazy import lazy_import
from uavrl.physics import CoverageSpec, Evaluation, evaluate_designs
from uavrl.physics.evaluator import record_fault
from uavrl.problems import BestTracker, Candidate, Problem, Scores, rank
from uavrl.reporting.records import DesignRecord, LeastTmax, Resolution, SolverResult

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

EDGE_TOL = 1e-9
"""A parameter within this fraction of the box width of an edge is on it."""


@dataclass
class Validation:
    """Candidates evaluated at the report resolution, best first."""

    ev: Evaluation
    scores: Scores
    order: Tensor  # indices into ev, best first
    search: list[dict[str, Any]]  # each candidate's scores where the solver found it

    @property
    def best(self) -> int:
        return int(self.order[0])

    def record(self, i: int, problem: Problem) -> dict[str, Any]:
        """Design ``i``'s report-resolution summary with the problem's scores."""
        out = self.ev.summary(i)
        for k, v in self.scores.items():
            out[k] = bool(v[i]) if v.dtype == torch.bool else float(v[i])
        out["search_objective"] = self.search[i].get("objective")
        return out


def validate(
    phys: Physics, problem: Problem, candidates: list[Candidate], spec: CoverageSpec | None = None
) -> Validation:
    """Evaluate the distinct ``candidates`` at the report resolution (or ``spec``) and order them."""
    seen: dict[tuple[float, ...], Candidate] = {}
    for c in candidates:
        seen.setdefault(tuple(c.params), c)
    params = torch.tensor(list(seen), dtype=torch.float64).reshape(-1, phys.curve.dim)
    ev = evaluate_designs(phys.curve, params, phys.energy, spec or phys.coverage, phys.device, phys.flight)
    ev.check_reportable()
    scores = problem.score(ev)
    return Validation(ev, scores, rank(problem, scores), [c.scores for c in seen.values()])


def box_edges(phys: Physics, params: list[float]) -> dict[str, str]:
    """``{parameter: "low" | "high"}`` for each searched parameter of ``params`` on an edge of
    ``curve.box`` (an unsearched one is where ``curve.*`` puts it, whatever its box)."""
    out = {}
    for j, name in enumerate(phys.curve.param_names):
        if name not in phys.space.names:
            continue
        lo, hi = float(phys.box[0, j]), float(phys.box[1, j])
        tol = EDGE_TOL * (hi - lo)
        if params[j] <= lo + tol:
            out[name] = "low"
        elif params[j] >= hi - tol:
            out[name] = "high"
    return out


def widenable(phys: Physics, params: list[float], edges: dict[str, str]) -> dict[str, bool]:
    """For each edge of ``edges``: can the box be widened there? Not when a design just past it is
    outside what the family accepts (its own limit, e.g. b <= rho, or a rule such as a <= b)."""
    out = {}
    for j, name in enumerate(phys.curve.param_names):
        if name not in edges:
            continue
        width = float(phys.box[1, j] - phys.box[0, j])
        nudged = torch.tensor([params], dtype=torch.float64)
        nudged[0, j] += (0.01 if edges[name] == "high" else -0.01) * width
        try:
            phys.curve.check_params(nudged)
            out[name] = True
        except ConfigError:
            out[name] = False
    return out


def resolution(spec: CoverageSpec) -> Resolution:
    return Resolution(spec.grid_n, spec.dt)


def solver_result(
    kind: str,
    solver: str,
    phys: Physics,
    problem: Problem,
    tracker: BestTracker,
    val: Validation,
    search: CoverageSpec,
    seed: int | None,
    **extra: Any,
) -> SolverResult:
    """``result.json`` of a solver of ``kind`` agent, optimizer or scan (see the module docstring);
    ``extra``: what the solver adds (a key of :class:`~uavrl.reporting.records.SolverResult`'s own, such as
    ``validation_evaluations``, replaces the value given here)."""
    names = list(phys.curve.param_names)
    params = [float(x) for x in val.ev.params[val.best]]
    edges = box_edges(phys, params)
    lt = tracker.least_tmax
    own = {f.name for f in fields(SolverResult)}
    result = SolverResult(
        kind=kind,
        solver=solver,
        problem=problem.describe(),
        curve=phys.curve.name,
        seed=seed,
        objective_unit=problem.unit,
        feasible=bool(val.record(val.best, problem)["feasible"]),
        searched=list(phys.space.names),
        design=dict(zip(names, params)),
        best=DesignRecord.from_json(val.record(val.best, problem), names),
        on_box_edge=edges,
        box_edge_widenable=widenable(phys, params, edges),
        candidates=[DesignRecord.from_json(val.record(int(i), problem), names) for i in val.order],
        evaluations=tracker.evaluations,
        validation_evaluations=len(val.ev),
        wall_time_s=tracker.wall_s(),
        trace=list(tracker.trace),
        search_resolution=resolution(search),
        report_resolution=resolution(phys.coverage),
        flight=val.ev.flight_summary(val.best),
        least_tmax=None
        if lt is None
        else LeastTmax(dict(zip(names, lt.params)), lt.scores.get("tmax_worst_s"), lt.scores.get("avg_power_w")),
        extra={k: v for k, v in extra.items() if k not in own},
    )
    return replace(result, **{k: v for k, v in extra.items() if k in own})


LINE_PARAMS = 8
"""A design of more parameters is not spelled out in the summary line (result.json has it)."""


def design_text(values: dict[str, float], fmt: str, where: str) -> str:
    """A design in words: ``name=value, ...``, or beyond :data:`LINE_PARAMS` parameters its size and
    period and the file (``where``) that holds every value."""
    if len(values) <= LINE_PARAMS:
        return ", ".join(f"{k}={v:{fmt}}" for k, v in values.items())
    tau = f"tau={values['tau']:{fmt}} s; " if "tau" in values else ""
    return f"a design of {len(values)} parameters ({tau}all in {where})"


def summary_line(result: SolverResult, folder: Any = None) -> str:
    """One human line, a run's last: the problem, family, solver and seed; the best design with its
    objective, average power (W), worst T_max (s) and feasibility at the report resolution (or why
    none is feasible, and what to try), any box edge; the run folder."""
    best, unit = result.best, result.objective_unit
    design = design_text(result.design, ".6g", "result.json")
    seed = "" if result.seed is None else f", seed {result.seed}"
    text = f"{result.problem_name} on {result.curve} ({result.solver}{seed}): "
    if result.feasible:
        text += (
            f"best {best.objective:.6g} {unit} at {design} (report resolution: {best.avg_power_w:.6g} W, "
            f"worst T_max {best.tmax_worst_s:.4g} s, feasible)"
        )
    elif _outside_enforced_limits(result):
        f = result.flight
        speed = "unbounded" if f["speed_max_mps"] is None else f"{f['speed_max_mps']:.4g} m/s"
        load = "unbounded" if f["load_factor_max"] is None else f"{f['load_factor_max']:.4g}"
        text += (
            f"INFEASIBLE at the report resolution: none of the {len(result.candidates)} validated designs "
            f"meets the constraints; the closest, {design}, is outside the fixed-wing limits "
            f"(flight.enforce=true) for {f['time_outside_s']:.4g} s of each {f['period_s']:.4g} s period "
            f"(speed up to {speed}, load factor up to {load})"
        )
    else:
        lt = result.least_tmax
        reached = f"{lt.tmax_worst_s:.4g} s" if lt is not None and lt.tmax_worst_s is not None else "unknown"
        text += (
            f"INFEASIBLE at the report resolution: none of the {len(result.candidates)} validated designs "
            f"meets the constraint (least worst T_max reached while searching: {reached}); closest design {design} "
            f"with worst T_max {best.tmax_worst_s:.4g} s"
        )
        text += _what_to_try(result, best.tmax_worst_s)
    if result.on_box_edge:
        can = result.box_edge_widenable
        edges = ", ".join(
            f"{k} at its {v} edge" + ("" if can.get(k, True) else " (the family's limit)")
            for k, v in result.on_box_edge.items()
        )
        wider = [k for k in result.on_box_edge if can.get(k, True)]
        text += f"; on the box edge ({edges})"
        if wider:
            text += ": widen " + ", ".join(f"curve.box.{k}" for k in wider)
    return text + ("" if folder is None else f" -> {folder}")


def _what_to_try(result: SolverResult, closest_s: float) -> str:
    """For a cap no design met: the cap the closest design meets and the other families (a search
    result: a better design may exist)."""
    cap = result.t_th_s
    if cap is None or not math.isfinite(closest_s):
        return ""
    from uavrl.physics.curves import CURVES

    others = " or ".join(f"curve={c}" for c in sorted(CURVES) if c != result.curve)
    return (
        f"; problem.t_th={cap:g} s is below what this search reached on {result.curve}: try "
        f"problem.t_th={math.ceil(closest_s):g} (the closest design's worst T_max)"
        + (f", or {others}" if others else "")
    )


def _outside_enforced_limits(result: SolverResult) -> bool:
    """Whether the result's best design breaks flight limits that bind (``flight.enforce``)."""
    f = result.flight
    return bool(f.get("limits", {}).get("enforced")) and not f.get("within_limits", True)


def write_figures(folder: Any, phys: Physics, val: Validation, result: SolverResult) -> None:
    """``best_maps.png`` and ``best_paths.png`` of the validated best design; the maps' title gives
    the numbers ``result`` reports of it (its ``best`` and ``problem``)."""
    from uavrl.reporting.plots import map_facts, plot_maps, plot_paths

    i = val.best
    p = val.ev.params[i].numpy()
    grid = val.ev.cov.as_grid
    facts = map_facts(phys.curve, val.ev.spec, p, result.best.to_json(), result.problem)
    plot_maps(
        folder.file("best_maps.png"),
        phys.curve,
        p,
        grid(val.ev.cov.pc)[i].numpy(),
        grid(val.ev.cov.tmax)[i].numpy(),
        facts,
    )
    plot_paths(folder.file("best_paths.png"), phys.curve, p)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _record_faults(name: str, rec: Any, window_s: float, floor_w: float) -> str | None:
    """Why one evaluated design of a result (``best``, a candidate, ``greedy_final``) cannot be read."""
    if not isinstance(rec, dict):
        return f"{name} is {type(rec).__name__}, not an object"
    if not _is_number(rec.get("objective")) or not isinstance(rec.get("feasible"), bool):
        return f"{name} needs a finite number objective and a true/false feasible"
    why = record_fault(rec, window_s, floor_w)
    return None if why is None else f"{name}: {why}"


def result_fault(result: Any, window_s: float, floor_w: float) -> str | None:
    """Why a ``result.json`` (read back, e.g. copied in from another machine) cannot be assembled or
    ranked (None when it can): the schema :func:`solver_result` writes, and the physics of every
    reported design (:func:`~uavrl.physics.evaluator.record_fault`: finite, T_max within the window
    ``window_s`` (s), power at or above the level-flight floor ``floor_w`` (W), fractions in [0, 1])."""
    if not isinstance(result, dict):
        return f"holds {type(result).__name__}, not a result object"
    need = {
        "objective_unit": str,
        "feasible": bool,
        "design": dict,
        "best": dict,
        "problem": dict,
        "curve": str,
        "trace": list,
        "evaluations": (int, float),
        "wall_time_s": (int, float),
    }
    for key, kind in need.items():
        if not isinstance(result.get(key), kind) or isinstance(result.get(key), bool) is not (kind is bool):
            return f"{key} is {result.get(key)!r}: allowed {getattr(kind, '__name__', 'a number')}"
    if not isinstance(result["problem"].get("name"), str):
        return "problem.name is missing"
    if not result["design"] or not all(_is_number(v) for v in result["design"].values()):
        return f"design={result['design']!r}: allowed finite numbers by parameter name"
    for key in ("evaluations", "wall_time_s"):
        if not _is_number(result[key]) or result[key] < 0:
            return f"{key}={result[key]!r}: allowed a finite number >= 0"
    for name in ("best", "greedy_final"):
        if name in result and (why := _record_faults(name, result[name], window_s, floor_w)):
            return why
    if result["best"]["feasible"] is not result["feasible"]:
        return "feasible and best.feasible disagree"
    search = result["best"].get("search_objective")
    if search is not None and not _is_number(search):
        return f"best.search_objective={search!r}: allowed a finite number"
    for i, point in enumerate(result["trace"]):
        ok = (
            isinstance(point, list)
            and len(point) >= 4
            and all(_is_number(x) for x in point[:2])
            and (point[2] is None or _is_number(point[2]))
            and isinstance(point[3], bool)
            and (len(point) < 5 or point[4] is None or _is_number(point[4]))
        )
        if not ok:
            return f"trace[{i}]={point!r}: allowed [evaluations, seconds, objective, feasible, least T_max or null]"
    least = result.get("least_tmax")
    if least is not None and (
        not isinstance(least, dict) or not (least.get("tmax_worst_s") is None or _is_number(least["tmax_worst_s"]))
    ):
        return f"least_tmax={least!r}: allowed an object with a number tmax_worst_s"
    return None
