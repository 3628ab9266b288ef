"""Planning a fleet: ``python -m uavrl.plan [plan=quick] [hydra/launcher=joblib]``.

Over a grid of scenarios (``plan.uavs`` x ``plan.requirements`` x ``plan.channels`` x ``plan.rho`` x
``plan.H``) and a list of caps on the worst T_max (``plan.caps``), finds for every cell the least
average power of any family (``plan.families``, every registered one by default; tau searched with
each family's own parameters when ``plan.search_tau``), and marks the cells where T_max = 0 is
certified infeasible apart from those where the search found nothing.

Each (family, cell) is one job (:mod:`uavrl.plan.cell`: a dense front over the searched parameters
at ``env.grid_n`` / ``env.dt``, every front design validated at ``coverage.*``); the jobs run as
Hydra multiruns under ``plan.dir/cells`` with ``resume=auto``, every one validated before the first
starts, so the same command again computes only the missing cells. Writes ``PLAN.md``,
``plan.json`` and ``plan_rho<rho>_H<H>.png`` into ``plan.dir``.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from uavrl.shell import app, orchestrator
from uavrl.configuration.config import compose, settings
from uavrl.core.errors import ConfigError
from uavrl.shell.orchestrator import Phase
from uavrl.physics import CURVES, FlightSpec, Scenario
from uavrl.plan import cell as cell_job
from uavrl.plan.cell import CellFacts, FormationError, FormationValidator, cell_facts
from uavrl.plan.assemble import (
    CELLS,
    FORMATION,
    assignments_of,
    cell_key,
    cell_physics,
    expected_cells,
    families_of,
    family_label,
    key_of,
    load_cells,
    plan_report,
)
from uavrl.plan.report import formation_rows, gaps, markdown, plot_heatmaps
from uavrl.physics.interference import partitions
from uavrl.plan.settings import ASSIGNMENT_TEXT, CELL_KEYS, PROXIMITY, RINGS, RINGS_FROM, CellSettings, PlanSettings
from uavrl.solvers.front import RINGS_PER_UAV
from uavrl.shell.estimates import at_least, expected_words
from uavrl.shell.resources import Limits, duration
from uavrl.shell.runs import RunFolder, check_writable_folder, refuse_foreign, refuse_linked_folder, refuse_links

PROG = "uavrl.plan"
OURS = (CELLS, "PLAN.md", "plan.json")
PLAN_WHAT = "a plan's folder holds only the cells, reports and figures the plan wrote"
PHYSICS_KEYS = ("scenario.", "flight.", "energy.", "coverage.")
"""The plan's overrides that a pasted ``uavrl.evaluate`` command of an answer needs too."""
SUBDIR = "N${cell.N}_K${cell.channels}_${cell.mode}${cell.requirement}_rho${cell.rho}_H${cell.H}"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # a FormationError is a bug, not bad input: nothing written, the cells kept
    return app.run_study(
        PROG,
        lambda: _main(argv),
        "finished cells are kept: run the same command again to continue",
        internal=(FormationError,),
    )


def check_argv(argv: list[str]) -> None:
    """Refuse what the planner sets itself: sweeps, ``resume=``, the cells' scenario keys, the family;
    a key a cell sets is refused with the ``plan.*`` override that asks for the same (:func:`plan_override`)."""
    for a in argv:
        key, _, value = a.lstrip("+~").partition("=")
        fix = plan_override(key, value)
        if fix is not None:
            where = "per job" if key.startswith("curve") else "per cell"
            raise ConfigError(f"{a}: the plan sets {key} {where}: use {fix}")
    orchestrator.check_own_sweeps(
        PROG, argv, "plan", "its cells from plan.uavs, plan.requirements, plan.channels, plan.rho and plan.H"
    )


def _as_list(value: str) -> str:
    """An override's value as a list override's value: ``3`` and a sweep's ``3,4`` as ``[3]``, ``[3,4]``."""
    value = value.strip()
    return value if value.startswith("[") else f"[{value}]"


def _channel_count(value: str) -> str:
    """``plan.channels`` for a ``scenario.channels`` override (per-UAV channel labels, or null: 0)."""
    import yaml

    try:
        labels = yaml.safe_load(value)
    except yaml.YAMLError:
        labels = None
    return f"[{len(set(map(str, labels)))}]" if isinstance(labels, list) and labels else "[0]"


def _assignments(value: str) -> str:
    """``plan.assignments`` for a ``cell.assignment`` / ``scenario.assignment`` override."""
    v = value.strip().strip("'\"")
    return PROXIMITY if v == PROXIMITY else ("all" if v.isdigit() else "roundrobin")


_PLAN_KEYS = {
    "N": ("plan.uavs", _as_list),
    "channels": ("plan.channels", _as_list),
    "mode": ("plan.requirement", str),
    "requirement": ("plan.requirements", _as_list),
    "rho": ("plan.rho", _as_list),
    "H": ("plan.H", _as_list),
    "assignment": ("plan.assignments", _assignments),
}
"""``cell.<key>``: the ``plan.*`` key that sets it (and the value it takes from the cell's)."""
_SCENARIO_KEYS = {
    **_PLAN_KEYS,
    "channels": ("plan.channels", _channel_count),
    "threshold": ("plan.requirement", str),
    "gamma_db": ("plan.requirements", _as_list),
}
"""``scenario.<key>`` of :data:`CELL_KEYS`: the ``plan.*`` key that sets it."""


def plan_override(key: str, value: str) -> str | None:
    """The ``plan.*`` override a user gives for ``key=value``, a key the planner sets on every cell or
    job (the known ``cell.*``, the cells' ``scenario.*``, ``curve``, ``curve.search``); None for any
    other key (an unknown ``cell.*`` is Hydra's to refuse)."""
    table = {f"cell.{k}": v for k, v in _PLAN_KEYS.items()}
    table.update({f"scenario.{k}": _SCENARIO_KEYS[k] for k in CELL_KEYS})
    if key in table:
        plan_key, shown = table[key]
        return f"{plan_key}={shown(value)}"
    if key == "curve":
        return f"plan.families={_as_list(value)} (the families the plan compares)"
    if key == "curve.search":
        searched = "true" if "tau" in value else "false"
        return (
            f"plan.search_tau={searched} (the plan searches each family's own parameters, with tau when "
            "plan.search_tau)"
        )
    return None


def family_overrides(family: str, s: PlanSettings) -> list[str]:
    """The overrides that make a cell job one of ``family``'s: the family and what it searches (its
    own parameters, and tau with ``plan.search_tau``; the rings: their construction)."""
    if family == RINGS:
        per = ",".join(RINGS_PER_UAV)
        return ["curve=formation", f"curve.per_uav=[{per}]", f"curve.search=[{per},tau]", "pareto.method=rings"]
    own = list(CURVES[family].own_names)
    search = own + (["tau"] if s.search_tau and "tau" in CURVES[family].param_names and "tau" not in own else [])
    return [f"curve={family}", f"curve.search=[{','.join(search)}]"]


def facts_of(s: PlanSettings, job_argv: list[str]) -> Callable[[str, dict[str, Any]], CellFacts | None]:
    """(family folder, a cell.json's ``cell``) -> the :class:`~uavrl.plan.cell.CellFacts` its scenario
    and family fix under the plan's overrides ``job_argv`` (None for a cell the plan does not report:
    of another family, or outside its grid). Each family's config is composed once, each cell's
    physics built once."""
    families = {family_label(f, s): f for f in s.families}
    grid = {
        (family_label(f, s), key_of(c, a))
        for c in expected_cells(s)
        for f in families_of(c, s)
        for a in assignments_of(c, s)
    }

    @cache
    def config(label: str) -> DictConfig:
        return compose("plan", [*job_argv, *family_overrides(families[label], s)])

    @cache
    def of(label: str, key: tuple[Any, ...]) -> CellFacts:
        fields = dict(zip(("N", "mode", "requirement", "channels", "rho", "H", "assignment"), key))
        return cell_facts(config(label), settings(CellSettings, OmegaConf.create(fields), "cell"))

    def facts(label: str, cell: dict[str, Any]) -> CellFacts | None:
        key = cell_key(cell)
        return of(label, key) if (label, key) in grid else None

    return facts


def phases(s: PlanSettings, job_argv: list[str]) -> list[Phase]:
    """One Hydra multirun per (family, channel count K): every fleet N >= K, requirement, rho, H; with
    ``plan.assignments=all`` one per (family, K >= 1, N), sweeping every partition of the N UAVs into K
    channels (``cell.assignment``)."""
    out = []
    cells = Path(s.dir) / CELLS
    grid = (
        f"cell.mode={s.requirement}",
        f"cell.requirement={','.join(repr(float(r)) for r in s.requirements)}",
        f"cell.rho={','.join(repr(float(r)) for r in s.rho)}",
        f"cell.H={','.join(repr(float(h)) for h in s.H)}",
    )
    per_n = len(s.requirements) * len(s.rho) * len(s.H)
    for family in s.families:
        head = (*job_argv, *family_overrides(family, s), *grid, f"hydra.sweep.dir={cells / family_label(family, s)}")
        for k in s.channels:
            ns = [
                n
                for n in s.uavs
                if n >= k
                and (n >= RINGS_FROM if family == RINGS else s.families_up_to is None or n <= s.families_up_to)
            ]
            if not ns:  # every fleet of this K is answered by formations (and the rings)
                continue
            what = f"{family}, {'own channels' if k == 0 else f'{k} channel(s)'}"
            if s.assignments == "all" and k >= 1:
                for n in ns:
                    parts = partitions(n, k)
                    out.append(
                        Phase(
                            f"{family} K={k} N={n}",
                            "plan.cell",
                            (
                                *head,
                                f"cell.N={n}",
                                f"cell.channels={k}",
                                f"cell.assignment={','.join(parts)}",
                                f"hydra.sweep.subdir={SUBDIR}_A${{cell.assignment}}",
                            ),
                            f"{what}, N = {n}, {len(parts)} assignment(s): {len(parts) * per_n} cell(s)",
                        )
                    )
                continue
            moving = s.assignments == PROXIMITY and k >= 1
            out.append(
                Phase(
                    f"{family} K={k}",
                    "plan.cell",
                    (
                        *head,
                        f"cell.N={','.join(map(str, ns))}",
                        f"cell.channels={k}",
                        *([f"cell.assignment={PROXIMITY}"] if moving else []),
                        f"hydra.sweep.subdir={SUBDIR}{'_Aproximity' if moving else ''}",
                    ),
                    f"{what}{' by proximity' if moving else ''}: {len(ns) * per_n} cell(s)",
                )
            )
    return out


def finished(out: Path, s: PlanSettings, facts: Callable[[str, dict[str, Any]], CellFacts | None]) -> int:
    """How many of the plan's (family, cell) jobs have finished (their cell.json checked against
    ``facts``, :func:`facts_of`)."""
    want = {
        (family_label(f, s), key_of(c, a))
        for c in expected_cells(s)
        for f in families_of(c, s)
        for a in assignments_of(c, s)
    }
    return len(want & set(load_cells(out, facts)))


def _main(argv: list[str]) -> int:
    if any(a in ("-h", "--help") for a in argv):
        from uavrl.shell.app import print_help

        print_help(__doc__ or "", "plan")
        return 0
    argv, launcher, validate_only = orchestrator.split_flags(argv)
    check_argv(argv)
    cfg = compose("plan", argv)
    s = settings(PlanSettings, cfg.plan, "plan")
    out = Path(s.dir)
    refuse_linked_folder(out, "plan.dir", PLAN_WHAT)
    check_writable_folder(s.dir, "plan.dir")
    refuse_foreign(out, "plan.dir", "a plan's", OURS, ("plan_",))
    refuse_links(out, "plan.dir", PLAN_WHAT, "remove it (a re-run of the plan computes that cell again)")
    # the jobs get every override but the plan's own lists (they choose cells, not what a cell computes)
    job_argv = [a for a in argv if not a.split("=", 1)[0].lstrip("+~").startswith("plan.")]
    todo = phases(s, job_argv)
    v = orchestrator.validate(
        todo,
        launcher,
        settings(Limits, cfg.limits, "limits"),
        "the plan's cell jobs",
        estimate=True,
        here=True,
        prog=PROG,
    )
    if v.error is not None:  # (first: a folder of another experiment's cells is named as that)
        raise ConfigError(f"{v.error} (nothing was run)")
    facts = facts_of(s, job_argv)
    done = finished(out, s, facts)  # every cell already there is checked before the first job runs
    n = v.jobs
    print(
        f"{PROG}: {n} cell job(s) valid ({len(expected_cells(s))} cell(s), {len(s.families)} famil(ies)); "
        f"expected to take {expected_words(at_least(v.estimate_s, v.seconds))} on this machine (from its measured rates; "
        f"at least {duration(v.seconds)} of computing together)",
        file=sys.stderr,
    )
    own = sum(c.channels == 0 and c.mode == "snr" for c in expected_cells(s))
    if own:
        print(
            f"{PROG}: then the certified formations of {own} own-channel cell(s) validated at the report "
            f"resolution (grid {cfg.coverage.grid_n}, dt {cfg.coverage.dt:g} s; each once, kept under "
            f"{out / CELLS / FORMATION})",
            file=sys.stderr,
        )
    if validate_only:
        return 0
    from uavrl.core.progress import progress_bar

    with progress_bar(total=n, initial=min(done, n), desc="plan cells", unit="cell") as bar:
        cell_job.progress = bar.update
        try:
            for phase in orchestrator.announced(todo, v, PROG, lines=False):
                code = orchestrator.run_here(phase, launcher)
                bar.n = min(n, finished(out, s, facts))  # jobs a launcher ran in other processes count too
                bar.refresh()
                if code:
                    print(
                        f"{PROG}: phase {phase.name} stopped (exit {code}); finished cells are kept: run the same "
                        "command again to continue",
                        file=sys.stderr,
                    )
                    return code
        finally:
            cell_job.progress = None
    scenario, flight = settings(Scenario, cfg.scenario, "scenario"), settings(FlightSpec, cfg.flight, "flight")
    physics = tuple(a for a in job_argv if a.lstrip("+~").startswith(PHYSICS_KEYS))
    resolution = tuple(f"coverage.{k}={cfg.coverage[k]!r}" for k in ("grid_n", "dt"))  # a preset's, too
    extra = (*(a for a in physics if a.split("=", 1)[0] not in ("coverage.grid_n", "coverage.dt")), *resolution)
    validator = FormationValidator(job_argv, out / CELLS / FORMATION)
    with progress_bar(total=own, desc="formations validated", unit="cell") as bar:
        physics_of = cell_physics(s, scenario, flight, extra, validator, bar.update)
    report = plan_report(s, load_cells(out, facts), physics_of, extra)
    report["formations"] = formation_rows(s, scenario, flight, extra, validator)
    figures = plot_heatmaps(out, report)
    about = [
        f"Grid: N in {report['uavs']}, requirement ({s.requirement}) in {report['requirements']} "
        f"{report['unit']}, channels {report['channels']} (0: own; {ASSIGNMENT_TEXT[s.assignments]}), ρ {report['rho']} m, H {report['H']} m; "
        f"caps {report['caps_s']} s; families {', '.join(report['families'])}. Fronts: "
        f"{cfg.pareto.method} (n = {cfg.pareto.n} per searched parameter) at grid {cfg.env.grid_n}, "
        f"dt {cfg.env.dt:g} s; validated at grid {cfg.coverage.grid_n}, dt {cfg.coverage.dt:g} s "
        f"(horizon {cfg.coverage.horizon:g} s)."
    ]
    g = gaps(report)
    if g.size:
        about.append(f"Found answers lie {g.min():.2f}–{g.max():.2f} % above the level-flight floor.")
    RunFolder(out).write_json("plan.json", report)
    RunFolder(out).write_text("PLAN.md", markdown(report, figures, about))
    print(
        f"written: {out / 'PLAN.md'}, {out / 'plan.json'}, {', '.join(str(out / f) for f in figures)}", file=sys.stderr
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
