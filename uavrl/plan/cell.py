"""One cell of a plan: the (worst T_max, average power) front of one family in one scenario, searched
at the search resolution (``env.grid_n``, ``env.dt``) and validated at the report resolution
(``coverage.*``). Written as ``cell.json`` into the cell's run folder; the planner
(:mod:`uavrl.plan.__main__`) runs these jobs as Hydra multiruns and assembles them.

Every design on the searched front is evaluated again at the report resolution, and only those
numbers answer a cap (:mod:`uavrl.plan.assemble`): a design whose worst T_max meets a cap only at the
coarse search resolution is never reported as meeting it. The certified formations that answer
beside the families are validated there too, through the same path (:class:`FormationValidator`).
"""

from __future__ import annotations

import copy
import json
import math
import shlex
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from uavrl.shell import app
from uavrl.configuration.config import compose, settings
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import Physics, build_physics
from uavrl.core.lazy import lazy_import
from uavrl.physics.bounds import covering_bound
from uavrl.physics.coverage import resolve_backend, window_length
from uavrl.plan.settings import CellSettings, PlanConfig, PlanSettings
from uavrl.shell.resources import RUN_FILES_BYTES, Outputs, batch_that_fits, check_evaluation, check_time, resolution_of
from uavrl.shell.runs import RunFolder
from uavrl.physics import evaluate_designs
from uavrl.solvers.front import FrontJob, compute_front, front_job, readings

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)

CELL_FILE = "cell.json"
POINT_BYTES = 1024
"""One validated design in cell.json beside its parameters (four readings, its flight envelope, a
certificate with two bands), with slack: measured 745-828 bytes for the spiral and the oval."""
PARAM_BYTES = 48
"""One design parameter in cell.json (an indented name and a float in full: about 40 bytes)."""

progress: Callable[[int], None] | None = None
"""Called with 1 after each cell finishes in this process that was not finished before (the planner's
overall progress bar, which starts from the cells already there)."""


@dataclass
class CellJob:
    cell: CellSettings
    front: FrontJob
    batch: int  # designs per physics call at the report resolution
    most_validated: int  # an upper bound on the front's size


def cell_config(cfg: DictConfig, cell: CellSettings) -> DictConfig:
    """A copy of ``cfg`` whose ``scenario.*`` is the cell's (``cfg`` is left as composed, so the run
    folder records the command's config)."""
    out = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    for key, value in cell.scenario_values().items():
        out.scenario[key] = value
    return out


EXPECTED_FRONT = 16
"""Front designs a cell is expected to validate, for the printed estimate (the bound, one per distinct worst
T_max of the search resolution, is what a refusal uses): measured 15.2 per cell on the default plan (median 8,
at most 69; spiral fronts 28 on average, oval ones 2) and 9 on plan=quick (at most 26), where the bound is 1002
and 343."""


def prepare(cfg: DictConfig) -> CellJob:
    root = settings(PlanConfig, cfg, "")
    settings(PlanSettings, cfg.plan, "plan")
    cell = root.cell
    local = cell_config(cfg, cell)
    try:
        phys = build_physics(local)
    except ConfigError as e:
        raise ConfigError(f"{cell.label}: {e}") from None
    from uavrl.envs.env_settings import EnvSettings
    from uavrl.solvers.objective import search_spec

    spec = search_spec(phys, settings(EnvSettings, local.env, "env"))
    front = front_job(local, phys, root.seed, spec)
    # the front holds at most one design per distinct worst T_max of the search resolution
    most = int(min(front.total, window_length(phys.curve, spec, phys.extremes()) / spec.dt + 2))
    res = resolution_of(phys.curve, phys.coverage, phys.energy, phys.extremes())
    backend = resolve_backend(phys.coverage.backend, phys.device, phys.scenario.N)
    check_evaluation(
        res, front.limits, backend, {"coverage.dt": phys.coverage.dt, "coverage.grid_n": phys.coverage.grid_n}
    )
    check_time(
        most,
        res,
        front.limits,
        f"validating up to {most} front designs of {cell.label} at the report resolution",
        "use a coarser coverage.* or env.dt",
        expected=min(most, EXPECTED_FRONT),
    )
    return CellJob(cell, front, batch_that_fits(res, front.limits, backend, front.pareto.batch), most)


@dataclass(frozen=True)
class CellFacts:
    """What a cell's scenario and family fix, computed from the plan's config and the cell's key
    (never read from its cell.json): what every cell.json is checked against when it is read back."""

    window_s: float  # the coverage window T_max is read over (s)
    floor_w: float  # the scenario's level-flight floor (W)
    tmax_zero_impossible: bool  # the static covering bound certifies worst T_max = 0 impossible
    curve: Any  # the family (its parameters and their allowed ranges: Curve.check_params)


def cell_facts(cfg: DictConfig, cell: CellSettings) -> CellFacts:
    """The :class:`CellFacts` of ``cell`` under ``cfg`` (the plan's config of one family's jobs);
    ConfigError (one line) when the cell is no scenario of that config."""
    phys = build_physics(cell_config(cfg, cell))
    return CellFacts(
        window_length(phys.curve, phys.coverage, phys.extremes()),
        phys.scenario.level_flight_min_power,
        bool(covering_bound(phys.scenario)["tmax_zero_impossible"]),
        phys.curve,
    )


def outputs(job: CellJob) -> Outputs:
    """cell.json (every validated design) and the run's files."""
    return Outputs(
        job.most_validated * (POINT_BYTES + PARAM_BYTES * job.front.phys.curve.dim) + 8192 + RUN_FILES_BYTES,
        job.front.limits,
        f"{job.cell.label}",
        "use a coarser env.dt",
    )


def summary(phys: Physics, cell: CellSettings, spec: Any) -> dict[str, Any]:
    """What every cell.json states beside its designs: the scenario in force, the bounds, the resolutions."""
    sc = phys.scenario
    return {
        "cell": {
            "N": cell.N,
            "mode": cell.mode,
            "requirement": cell.requirement,
            "channels": cell.channels,
            "rho": cell.rho,
            "H": cell.H,
            "assignment": cell.assignment,
        },
        "scenario": {
            "gamma_db": sc.gamma_db,
            "threshold": sc.threshold,
            "channels": None if sc.channels is None else list(sc.channels),
            "n_channels": sc.n_channels,
            "assignment": sc.assignment,
            "gamma_eff_db": 10.0 * float(np.log10(sc.gamma_eff)),
            "coverage_radius_m": sc.coverage_radius,
        },
        "curve": phys.curve.name,
        "searched": list(phys.space.names),
        "floor_w": sc.level_flight_min_power,
        "flight_enforced": phys.flight.enforce,
        "covering": covering_bound(sc),
        "window_s": window_length(phys.curve, phys.coverage, phys.extremes()),
        "search_resolution": {"grid_n": spec.grid_n, "dt_s": spec.dt},
        "report_resolution": {"grid_n": phys.coverage.grid_n, "dt_s": phys.coverage.dt},
    }


def _number(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def report_readings(p: Physics, params: Any, batch: int) -> Iterator[tuple[int, Any, np.ndarray, np.ndarray]]:
    """Designs ``params`` (M, D) of ``p``'s family evaluated at the report resolution (``p.coverage``)
    in batches of ``batch``: per batch its first row, its :class:`~uavrl.physics.evaluator.Evaluation`
    and its readings (worst T_max in s, average power in W: :func:`uavrl.solvers.front.readings`).
    What every answer of a plan is read from: a front's designs (:func:`run`) and the certified
    formations (:class:`FormationValidator`)."""
    window_s, floor_w = window_length(p.curve, p.coverage, p.extremes()), p.scenario.level_flight_min_power
    for lo in range(0, params.shape[0], batch):
        ev = evaluate_designs(p.curve, params[lo : lo + batch], p.energy, p.coverage, p.device, p.flight)
        yield (lo, ev, *readings(ev, window_s, floor_w))


def run(job: CellJob, folder: RunFolder, resumed: bool) -> int:
    from uavrl.core.progress import progress_bar

    p = job.front.phys
    counted = folder.file(CELL_FILE).is_file()  # a finished cell computed again: the plan counted it already
    with progress_bar(
        total=job.front.total,
        desc=job.cell.label + (" rings" if job.front.pareto.method == "rings" else f" {p.curve.name}"),
        unit="design",
        leave=False,
    ) as bar:
        points = compute_front(job.front, bar.update)
    front = points.front()
    params = torch.as_tensor(points.params[front], dtype=torch.float64)
    validated = []
    for lo, ev, tmax, power in report_readings(p, params, job.batch):  # every front design again
        for i in range(len(ev)):
            k = front[lo + i]
            row = {
                "design": ev.design(i),
                "search_tmax_s": float(points.tmax_s[k]),
                "search_power_w": float(points.power_w[k]),
                "tmax_worst_s": _number(tmax[i]),
                "avg_power_w": _number(power[i]),
                "flight": ev.flight_summary(i),
            }
            cert = ev.certificate(i)  # UAVs circling the centre on own channels (the rings): grid-free
            if cert is not None:
                row["certificate"] = cert
            validated.append(row)
    folder.write_json(
        CELL_FILE,
        {
            **summary(p, job.cell, job.front.resolution),
            "evaluations": int(points.params.shape[0]),
            "validated": validated,
        },
    )
    if progress is not None and not counted:
        progress(1)
    return 0


FORMATION_KEYS = (
    "curve.harmonics",
    "curve.center",
    "curve.coef",
    "curve.tau",
    "scenario.N",
    "scenario.gamma_db",
    "scenario.rho",
    "scenario.H",
)
"""The keys a formation's printed command (:func:`uavrl.physics.formations.formation_command`) sets
per cell, each a number or a list of numbers: set on the plan's config composed once with the rest
(Hydra's override parser takes seconds over a list of a thousand coefficients)."""
VALIDATION_KEYS = ("grid_n", "dt_s", "window_s", "grid_points", "uavs", "tmax_worst_s", "pc_min", "avg_power_w")
"""What a formation answer's ``validated`` holds (:class:`FormationValidator`)."""
POWER_RTOL = 1e-9
"""How far a formation's power from the maps' evaluator may lie from its closed form (relative):
on a steady circle eq. (8) is the same at every instant, so the sampled mean of ``curve=fourier``
differs from c1 v^3 + (c2/v)(1 + v^4/(g^2 r^2)) by rounding alone (measured: at most a few 1e-15
over the fleet plan's formations)."""


class FormationError(RuntimeError):
    """A certified formation whose printed design, evaluated at the report resolution, reads a worst
    T_max above 0, another fleet or a power other than its closed form: its certificate and its design
    disagree, a bug of the planner or of :mod:`uavrl.physics.formations`, never bad input."""


class FormationValidator:
    """Evaluates certified formations at a plan's report resolution, as every answer is
    (:func:`report_readings`): each formation's printed ``python -m uavrl.evaluate`` command, its
    words set on the plan's config with the plan's overrides ``base`` (composed once; the command's
    own keys win), so the physics, the flight limits and ``coverage.*`` are the cells'. Each
    command is evaluated once; with ``store`` (a folder) its validation is kept there
    (``N<N>_<hash of the command>.json``), so a plan run again, or after an interrupt, reads it back
    (checked as a fresh one is) instead of evaluating it again."""

    def __init__(self, base: Sequence[str] = (), store: Path | None = None) -> None:
        self.base = tuple(base)
        self.store = store
        self._configs: dict[tuple[str, ...], dict[str, Any]] = {}
        self._done: dict[str, dict[str, Any]] = {}

    def __call__(self, command: str, uavs: int, closed_w: float, label: str) -> dict[str, Any]:
        """The validation of the formation of ``uavs`` UAVs that ``command`` flies, whose closed-form
        fleet-mean power is ``closed_w`` (W): the resolution it was read at (``grid_n``, ``dt_s`` in s,
        ``window_s`` in s, ``grid_points``), the ``uavs`` it flew, its worst T_max (s), least P_c and
        average power (W) there. :class:`FormationError` naming ``label`` (the cell) where the worst
        T_max is not 0, the fleet is not ``uavs`` or the power differs from ``closed_w`` beyond
        :data:`POWER_RTOL`."""
        if command not in self._done:
            kept = self._kept(command, uavs)
            if kept is None or _fault(kept, uavs, closed_w):  # a kept file that fails is evaluated again
                kept = self._validate(command, uavs)
            self._done[command] = kept
        v = self._done[command]
        why = _fault(v, uavs, closed_w)
        if why:
            raise FormationError(
                f"internal error: {label}: the certified formation's design, evaluated at the report "
                f"resolution (grid {v['grid_n']}, dt {v['dt_s']:g} s), {why}"
            )
        return v

    def _file(self, command: str, uavs: int) -> str:
        import hashlib

        return f"N{uavs}_{hashlib.sha256(command.encode()).hexdigest()[:16]}.json"

    def _kept(self, command: str, uavs: int) -> dict[str, Any] | None:
        """The kept validation of ``command`` (None: none, or one of another command or resolution)."""
        if self.store is None or not (self.store / self._file(command, uavs)).is_file():
            return None
        try:
            obj = json.loads(RunFolder(self.store).read_text(self._file(command, uavs)))
            v = obj["validated"]
            spec = self._config(command)["coverage"]
            keep = (
                obj["command"] == command
                and (v["grid_n"], v["dt_s"]) == (spec["grid_n"], float(spec["dt"]))
                and all(isinstance(v[k], (int, float)) for k in VALIDATION_KEYS)
            )
        except (OSError, ValueError, KeyError, TypeError):
            return None
        return {k: v[k] for k in VALIDATION_KEYS} if keep else None

    def _words(self, command: str) -> tuple[tuple[str, ...], list[str]]:
        """A formation's command as (the plan's config's overrides it shares with other cells, its own words)."""
        words = shlex.split(command)
        if words[:3] != ["python", "-m", "uavrl.evaluate"]:
            raise FormationError(f"internal error: a formation's command is no uavrl.evaluate command: {command}")
        words = words[3:]
        per_cell = [w for w in words if w.split("=", 1)[0] in FORMATION_KEYS]
        keys = {w.split("=", 1)[0] for w in words}
        fixed = tuple(a for a in self.base if a.split("=", 1)[0].lstrip("+~") not in keys)
        return fixed + tuple(w for w in words if w not in per_cell), per_cell

    def _config(self, command: str) -> dict[str, Any]:
        """The plan's config (a plain dict) of ``command``'s shared words, composed once per such words."""
        fixed, _ = self._words(command)
        if fixed not in self._configs:
            self._configs[fixed] = OmegaConf.to_container(compose("plan", list(fixed)), resolve=True)
        return self._configs[fixed]

    def _validate(self, command: str, uavs: int) -> dict[str, Any]:
        cfg = copy.deepcopy(self._config(command))
        for w in self._words(command)[1]:  # numbers and lists of numbers (formation_command prints them with repr)
            key, _, value = w.partition("=")
            group, _, name = key.partition(".")
            cfg[group][name] = json.loads(value)
        p = build_physics(OmegaConf.create(cfg))
        ((_, ev, tmax, power),) = report_readings(p, p.design.reshape(1, -1), 1)
        v = {
            "grid_n": int(ev.spec.grid_n),
            "dt_s": float(ev.spec.dt),
            "window_s": window_length(p.curve, p.coverage, p.extremes()),
            "grid_points": int(ev.cov.points.shape[0]),
            "uavs": int(p.scenario.N),
            "tmax_worst_s": float(tmax[0]),
            "pc_min": float(ev.cov.coverage_min[0]),
            "avg_power_w": float(power[0]),
        }
        if self.store is not None:
            RunFolder(self.store).write_json(self._file(command, uavs), {"command": command, "validated": v})
        return v


def _fault(v: dict[str, Any], uavs: int, closed_w: float) -> str | None:
    """Where a formation's validation ``v`` contradicts its certificate (T_max = 0 over the continuum
    cell, so P_c = 1 on any grid), its fleet of ``uavs`` or its closed-form power ``closed_w`` (W)."""
    if v["uavs"] != uavs:
        return f"flies {v['uavs']} UAV(s), the cell has {uavs}"
    if not (v["tmax_worst_s"] == 0.0 and v["pc_min"] == 1.0):
        return (
            f"reads worst T_max {v['tmax_worst_s']!r} s, least P_c {v['pc_min']!r}; its certificate says T_max = 0 "
            "over the continuum cell"
        )
    if not math.isclose(v["avg_power_w"], closed_w, rel_tol=POWER_RTOL, abs_tol=0.0):
        return f"gives {v['avg_power_w']!r} W, its closed form (eq. 16 on circles) {closed_w!r} W"
    return None


ENTRY = app.Entry(
    "plan",
    prepare,
    run,
    may_change=("limits", "pareto.batch", "plan"),
    reports_only=("plan",),  # a preset's plan.* (its lists, caps, families) never changes what a cell computes
    doc=__doc__,
    outputs=(CELL_FILE,),
    writes=outputs,
    continues_alone=False,
    sections=("env", "pareto", "limits"),
)
