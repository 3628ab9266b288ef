"""Every solver on every problem, on the same footing: ``python -m uavrl.compare [compare=quick]``.

Runs, as Hydra multiruns whose jobs write their own folders (``compare.dir``):

1. the ground truth of every case (``truth/<case>``: ``uavrl.scan``'s solver);
2. every solver (``compare.solvers``: td3, ddpg, td3_nolearn (the same collector, random starts and
   noise, no gradient step), cmaes, de, sobol, random, tpe) on every case (``compare.cases``: P1, P2,
   P3a, P3b, P4 at a feasible and an infeasible T_th on the spiral, P4 on the oval) for
   ``compare.seeds`` seeds, each under one budget of ``compare.budget`` objective evaluations (every
   evaluation counts: resets and greedy episodes too) (``jobs/<case>/<solver>/s<seed>``);

then assembles ``COMPARE.md``, ``compare.json`` and ``convergence_<case>.png`` from the folders. Jobs
run with ``resume=auto``: an interrupted comparison re-run with the same command re-runs only the
missing jobs and re-assembles; ``only_assemble=true`` assembles what is there (jobs run on other
machines copied in, say). Launchers: ``hydra/launcher=joblib`` (local processes),
``submitit_local`` / ``submitit_slurm`` (clusters); see docs/scaling.md.
"""

from __future__ import annotations

import dataclasses
import math
import shlex
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from uavrl.shell import app, orchestrator
from uavrl.core import interrupt
from uavrl.configuration.config import check_sections, compose, settings
from uavrl.core.errors import ConfigError, check_choice, check_once
from uavrl.shell.estimates import announce
from uavrl.configuration.experiment import CaseSettings
from uavrl.shell.orchestrator import Phase
from uavrl.shell.resources import Limits
from uavrl.problems import PROBLEMS, Problem
from uavrl.shell.runs import RunFolder, check_writable_folder, refuse_foreign
from uavrl.reporting.results import design_text
from uavrl.reporting.records import DesignRecord, SolverResult, TracePoint
from uavrl.core.settings import Settings, setting
from uavrl.solvers import agent, optimizer, scan
from uavrl.solvers.common import SEARCH_SECTIONS
from uavrl.solvers.agent import TrainConfig
from uavrl.solvers.optimizer import OptimizeConfig

KINDS = {"agent": agent, "optimizer": optimizer, "scan": scan}
BEST_KNOWN = "best known"
"""How reports name a ground truth that is the best design of the comparison's own runs."""
CERTIFIED = "certified"
"""``case.truth: certified``: the optimum known in closed form and certified without a grid
(:func:`certified_truth`), validated at the report resolution; no truth job runs for it."""


@dataclass(frozen=True)
class CompareSettings(Settings):
    """``compare.*``: what is compared, under which budget, where."""

    section = "compare"

    name: str = setting("default", doc="the preset's name")
    budget: int = setting(2000, doc="objective evaluations per job (training resolution)", ge=1, le=10**9, integer=True)
    seeds: int = setting(5, doc="seeds per (case, solver)", ge=1, le=1000, integer=True)
    cases: tuple[str, ...] = setting(default_factory=tuple, doc="options of conf/case/ to run")
    solvers: tuple[str, ...] = setting(default_factory=tuple, doc="options of conf/solver/ to run")
    dir: str = setting("runs/compare", doc="folder of the jobs and the assembled report")
    within: float = setting(
        0.01, doc="energy problems: 'reached' means within this fraction of the ground truth", gt=0.0, lt=1.0
    )

    def check(self) -> None:
        for key, group in (("cases", "case"), ("solvers", "solver")):
            values = tuple(getattr(self, key))
            if not values:
                raise ConfigError(
                    f"compare.{key}=[]: allowed a non-empty list of options of the {group} group "
                    f"(conf/{group}/ and hydra.searchpath)"
                )
            check_once(f"compare.{key}", values)
            object.__setattr__(self, key, values)

    def check_options(self, argv: list[str]) -> None:
        """Every listed case and solver is an option of its group, the package's own or a plugin's
        (``hydra.searchpath`` on ``argv``)."""
        from uavrl.configuration.config import group_options

        for key, group in (("cases", "case"), ("solvers", "solver")):
            allowed = group_options("compare", group, argv)
            for v in getattr(self, key):
                check_choice(f"compare.{key}", v, allowed)


@dataclass(frozen=True)
class SolverSettings(Settings):
    section = "solver"

    name: str = setting("td3", doc="the solver's name (its file in conf/solver/)")
    kind: str = setting("agent", doc="agent | optimizer | scan", choices=tuple(KINDS))


@dataclass(frozen=True)
class CompareConfig(TrainConfig, OptimizeConfig):
    """``conf/compare.yaml``: the union of what the solvers read, plus the comparison's keys."""

    scan: Any = None
    compare: Any = None
    case: CaseSettings = setting(default_factory=CaseSettings, doc="the case this job solves")
    solver: SolverSettings = setting(default_factory=SolverSettings, doc="the solver this job runs")
    only_assemble: bool = setting(False, doc="assemble the report from compare.dir without running jobs")


# ---- one job ----------------------------------------------------------------------------------
def job_prepare(cfg: DictConfig) -> tuple[str, Any]:
    settings(CompareSettings, cfg.compare, "compare")
    root = settings(CompareConfig, cfg, "")
    plan = KINDS[root.solver.kind].prepare(cfg)
    if root.solver.kind in ("agent", "optimizer"):  # (the scan names its refinement: scan_zoom)
        plan = dataclasses.replace(plan, name=root.solver.name)
    return root.solver.kind, plan


def job_outputs(prepared: tuple[str, Any]) -> Any:
    """What the job will write (checkpoints, logs, results, arrays and figures of its kind)."""
    kind, plan = prepared
    return KINDS[kind].outputs(plan)


def job_run(prepared: tuple[str, Any], folder: RunFolder, resumed: bool) -> int:
    kind, plan = prepared
    return KINDS[kind].run(plan, folder, resumed)


ENTRY = JOB = app.Entry(
    "compare",
    job_prepare,
    job_run,
    may_change=tuple(sorted({*agent.MAY_CHANGE, *optimizer.MAY_CHANGE, *scan.MAY_CHANGE})),
    doc=__doc__,
    check_resumable=agent.check_resumable,
    continues_alone=False,
    writes=job_outputs,
    sections=("compare", *SEARCH_SECTIONS),
)


# ---- the whole comparison ---------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    """Run the ground truth, then every solver, then assemble; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    folder: list[Path] = []  # compare.dir, once known

    def kept() -> str:
        if not (folder and (folder[0] / RECORD).is_file()):  # no comparison there yet: no job has run
            return "nothing was written"
        return f"finished jobs are kept: continue with: {continue_command(argv)}"

    return app.run_study("uavrl.compare", lambda: _main(argv, folder), kept)


def _main(argv: list[str], folder: list[Path]) -> int:
    validate_only = app.VALIDATE_FLAG in argv
    argv = [a for a in argv if a != app.VALIDATE_FLAG]
    if any(a in ("-h", "--help") or a.split("=")[0] in app.HYDRA_FLAGS for a in argv):
        return app.main(JOB, argv)
    orchestrator.check_own_sweeps("uavrl.compare", argv, "compare", "compare.cases, compare.solvers and compare.seeds")
    cfg = compose("compare", argv)  # case=<name> checked as any group's option
    argv = one_case(argv)
    cfg = compose("compare", argv)
    c = settings(CompareSettings, cfg.compare, "compare")  # first: the root's budget follows compare.budget
    c.check_options(argv)
    root = settings(CompareConfig, cfg, "")
    check_sections("compare", cfg, JOB.sections)
    if not root.only_assemble:
        check_writable_folder(c.dir, "compare.dir")
    out = Path(c.dir)
    folder.append(out)
    c = check_record(out, c, argv, assemble_only=root.only_assemble)
    exp = experiment_argv(out, c, argv, root.only_assemble)
    kinds = {case: truth_kind(case, exp) for case in c.cases}
    # computed before any job runs: a case the closed form does not fit is refused first
    certified = {case: certified_truth(case, exp) for case, kind in kinds.items() if kind == CERTIFIED}
    if not root.only_assemble:
        least = check_total_time(c, argv, settings(Limits, cfg.limits, "limits"))
        phases = comparison_phases(c, argv)
        # every job of both phases, before the first runs
        v = orchestrator.validate(phases, [], estimate=True, here=True, prog="uavrl.compare")
        if v.error is not None:
            print(f"uavrl.compare: error: {v.error.message}", file=sys.stderr)
            return 2
        announce("uavrl.compare", v.jobs, v.expected, max(least, v.seconds))
        if validate_only:
            return 0
        interrupt.pause_point("study-validated")
        import json

        before = json.loads((out / RECORD).read_text()) if (out / RECORD).is_file() else None
        RunFolder(out).write_json(RECORD, _record(c, argv, before))
        for phase in orchestrator.announced(phases, v, "uavrl.compare"):
            code = orchestrator.run_here(phase, [])
            if code > 128:  # interrupted: the finished jobs are kept and the same command continues
                print(
                    f"uavrl.compare: interrupted by signal {code - 128}; finished jobs are kept: continue with: "
                    f"{continue_command(argv)}",
                    file=sys.stderr,
                )
            if code:
                return code
    report = assemble(out, c, case_physics(exp), kinds, certified)
    print(report["headline_markdown"])
    print(f"written: {out / 'COMPARE.md'}, {out / 'compare.json'}", file=sys.stderr)
    return 0


def one_case(argv: list[str]) -> list[str]:
    """``case=<name>`` of the whole comparison: the comparison of that case alone
    (``compare.cases=[<name>]``; the jobs set ``case`` themselves); ConfigError beside ``compare.cases=``."""
    cases = [a for a in argv if a.startswith("case=")]
    if not cases:
        return argv
    listed = [a for a in argv if a.split("=", 1)[0].lstrip("+") == "compare.cases"]
    if listed:
        raise ConfigError(
            f"{cases[-1]} beside {listed[-1]}: a case is the comparison of that one case "
            "(compare.cases=[<name>]): give one of them"
        )
    return [*(a for a in argv if a not in cases), f"compare.cases=[{cases[-1].split('=', 1)[1]}]"]


def comparison_phases(c: CompareSettings, argv: list[str]) -> list[Phase]:
    """The ground truth of every case, then every solver x seed on every case: two sweeps of the
    comparison's jobs (``ENTRY``) under ``compare.dir``."""
    out, cases = Path(c.dir), f"case={','.join(c.cases)}"
    scanned = [case for case in c.cases if truth_kind(case, argv) == "scan"]
    truth = [
        Phase(
            "truth",
            "compare",
            (
                *argv,
                f"case={','.join(scanned)}",
                "solver=scan",
                f"hydra.sweep.dir={out / 'truth'}",
                "hydra.sweep.subdir=${case.name}",
            ),
            "the ground truth of every case",
        )
    ]
    return [
        *(truth if scanned else []),
        Phase(
            "jobs",
            "compare",
            (
                *argv,
                cases,
                f"solver={','.join(c.solvers)}",
                f"seed=range({c.seeds})",
                f"hydra.sweep.dir={out / 'jobs'}",
                "hydra.sweep.subdir=${case.name}/${solver.name}/s${seed}",
            ),
            "every solver and seed on every case",
        ),
    ]


def truth_kind(case: str, argv: list[str]) -> str:
    """``case.truth`` of ``case`` under the comparison's overrides ``argv``: ``scan``, ``best_known``
    or ``certified``."""
    return settings(CaseSettings, compose("compare", [*argv, f"case={case}"]).case, "case").truth


def best_known(runs: dict[str, list[SolverResult]]) -> SolverResult | None:
    """The ground truth of a ``best_known`` case: the best validated result (report resolution) of
    every solver and seed in ``runs`` (solver -> results): a feasible one before any infeasible,
    then the lowest objective (every problem minimises), for infeasible ones the least worst T_max;
    ties keep the first (solvers in order, seeds in order). None without any result. It carries
    ``known_from`` (``"<solver> seed <s>"``) and ``truth_kind`` :data:`BEST_KNOWN`."""
    every = [(solver, r) for solver, rs in runs.items() for r in sorted(rs, key=lambda r: r.seed or 0)]
    if not every:
        return None

    def rank(item: tuple[str, SolverResult]) -> tuple[int, float]:
        r = item[1]
        return (0, r.best.objective) if r.feasible else (1, r.best.tmax_worst_s)

    solver, r = min(every, key=rank)
    return r.with_extra(known_from=f"{solver} seed {r.seed}", truth_kind=BEST_KNOWN)


def certified_truth(case: str, argv: list[str]) -> SolverResult:
    """The ground truth of a ``certified`` case: the optimum of one regular ring of the formation
    family (:func:`uavrl.physics.formations.ring_optimum`: P4 at T_th = 0 s with r and tau searched,
    own channels), evaluated at the training resolution and validated at the report resolution like
    any solver's best (``result.json``'s schema, ``truth_kind`` :data:`CERTIFIED`). ConfigError,
    naming the case, where the closed form does not apply or its design fails at the report resolution."""
    from uavrl.physics import evaluate_designs
    from uavrl.physics.formations import ring_optimum
    from uavrl.problems import BestTracker
    from uavrl.reporting.results import solver_result, validate
    from uavrl.solvers.common import search_setup

    s = search_setup(compose("compare", [*argv, f"case={case}"]))
    phys, problem, names = s.phys, s.problem, list(s.phys.curve.param_names)
    t_th = getattr(problem.config, "t_th", None)
    if (
        phys.curve.name != "formation"
        or phys.curve.per_uav
        or set(phys.space.names) != {"r", "tau"}
        or problem.kind != "min_power_outage_cap"
        or t_th != 0
        or phys.scenario.reuse
    ):
        raise ConfigError(
            f"case {case}: case.truth=certified: allowed for P4 at problem.t_th=0 on curve=formation "
            "with curve.search=[r,tau], no curve.per_uav and own channels (one regular ring, "
            "uavrl.physics.formations.ring_optimum): use case.truth=scan"
        )
    j_r, j_tau = names.index("r"), names.index("tau")
    design = phys.design.clone()
    opt = ring_optimum(
        phys.scenario,
        float(design[0, names.index("turns")]),
        (float(phys.box[0, j_r]), float(phys.box[1, j_r])),
        (float(phys.box[0, j_tau]), float(phys.box[1, j_tau])),
    )
    if opt is None:
        raise ConfigError(
            f"case {case}: case.truth=certified: no ring of {phys.scenario.N} UAVs in curve.box.r covers "
            "the cell: there is no certified optimum (use case.truth=scan)"
        )
    design[0, j_r], design[0, j_tau] = opt.radius_m, opt.tau_s
    tracker = BestTracker(problem)
    ev = evaluate_designs(phys.curve, design, phys.energy, s.spec, phys.device, phys.flight)
    tracker.update(design, problem.score(ev))
    result = solver_result(
        CERTIFIED, "ring_optimum", phys, problem, tracker, validate(phys, problem, tracker.candidates()), s.spec, None
    )
    if not result.feasible:
        raise ConfigError(
            f"case {case}: case.truth=certified: the certified design r={opt.radius_m:.6g} m, "
            f"tau={opt.tau_s:.6g} s is infeasible at the report resolution (outside enforced flight "
            "limits?): use case.truth=scan"
        )
    return result.with_extra(
        truth_kind=CERTIFIED,
        known_from=f"closed form: r = {opt.radius_high_m:.7g} m less 2.5 mm (covering for r in "
        f"[{opt.radius_low_m:.7g}, {opt.radius_high_m:.7g}] m), the speed of least "
        f"power there; infimum {opt.infimum_w:.8g} W",
    )


def continue_command(argv: list[str]) -> str:
    """The command that continues an interrupted comparison run with ``argv``: the same one (its jobs
    resume with ``resume=auto``), quoted for a POSIX shell."""
    return " ".join(["python -m uavrl.compare", *map(shlex.quote, argv)])


def assemble_command(settings: dict[str, Any]) -> str:
    """The command that rewrites a comparison's report from its folder (``settings`` as in
    compare.json: the preset's name and the folder), quoted for a POSIX shell."""
    preset = [] if settings["name"] == "default" else [f"compare={settings['name']}"]
    folder = [f"compare.dir={settings['dir']}"] if settings.get("dir") else []
    return continue_command([*preset, *folder, "only_assemble=true"])


# ---- what a comparison folder holds ----------------------------------------------------------
RECORD = "comparison.json"
"""The settings a comparison folder's jobs were run with (written before the first job)."""
SHAPING = ("compare", "compare.dir", "compare.cases", "compare.solvers", "compare.within", "only_assemble")
"""Overrides that choose what is run or reported but leave every job's experiment as it is."""
OURS = ("truth", "jobs", RECORD, "COMPARE.md", "compare.json", ".lock")


def _record(c: CompareSettings, argv: list[str], before: dict[str, Any] | None = None) -> dict[str, Any]:
    """What :data:`RECORD` holds: the experiment (preset, budget, seeds, overrides), and every case
    and solver run into the folder so far (``before``'s and this run's), which ``only_assemble``
    reports unless told otherwise."""
    seen = before or {}
    return {
        "name": c.name,
        "budget": c.budget,
        "seeds": c.seeds,
        "overrides": sorted(a for a in argv if a.split("=", 1)[0] not in SHAPING),
        "cases": list(dict.fromkeys([*seen.get("cases", []), *c.cases])),
        "solvers": list(dict.fromkeys([*seen.get("solvers", []), *c.solvers])),
    }


def experiment_argv(out: Path, c: CompareSettings, argv: list[str], assemble_only: bool) -> list[str]:
    """The overrides the jobs under ``out`` ran with: ``argv``, or for ``only_assemble`` the recorded
    preset and overrides (:data:`RECORD`, checked by :func:`check_record`)."""
    import json

    if assemble_only and (out / RECORD).is_file():
        return [f"compare={c.name}", *json.loads((out / RECORD).read_text())["overrides"]]
    return argv


def check_record(out: Path, c: CompareSettings, argv: list[str], assemble_only: bool) -> CompareSettings:
    """The comparison settings to use for ``out``: a new comparison needs a new or empty folder (or
    one of its own); a re-run must keep the recorded experiment (only ``SHAPING`` keys may change);
    ``only_assemble`` reports with the recorded budget, seeds and preset and refuses other overrides."""
    import json

    path = out / RECORD
    if not path.is_file():
        if not assemble_only:
            refuse_foreign(out, "compare.dir", "a comparison's", OURS, ("convergence_",))
        return c
    try:
        rec = json.loads(path.read_text())
        recorded = {k: rec[k] for k in ("name", "budget", "seeds", "overrides")}
    except (OSError, ValueError, KeyError, TypeError):
        raise ConfigError(
            f"compare.dir={str(out)!r}: {RECORD} is unreadable: remove it or choose another folder"
        ) from None
    if assemble_only:
        other = [a for a in argv if a.split("=", 1)[0] not in SHAPING]
        if other:
            raise ConfigError(f"only_assemble=true reports the jobs as they were run ({path}): leave out {other[0]}")
        given = {a.split("=", 1)[0] for a in argv}
        # the cases and solvers run into the folder, unless the command line picks some
        shown = {
            k: tuple(map(str, rec[k]))
            for k in ("cases", "solvers")
            if f"compare.{k}" not in given and isinstance(rec.get(k), list) and rec[k]
        }
        return replace(c, name=recorded["name"], budget=recorded["budget"], seeds=recorded["seeds"], **shown)
    now = _record(c, argv)
    for k in ("name", "budget", "seeds", "overrides"):
        if now[k] != recorded[k]:
            raise ConfigError(
                f"compare.dir={str(out)!r} holds a comparison run with {k}={recorded[k]!r} (now "
                f"{now[k]!r}): run it with the same settings, or choose another compare.dir"
            )
    return c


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


def check_total_time(c: CompareSettings, argv: list[str], limits: Limits) -> float:
    """Refuse a comparison whose solver jobs together (cases x solvers x seeds, ``compare.budget``
    evaluations each at the training resolution) take longer than ``limits.hours`` even at the
    optimistic rate of :func:`uavrl.shell.resources.check_time`; returns that lower bound in s. Each job is
    also checked alone when it is validated."""
    from uavrl.envs.env_settings import EnvSettings
    from uavrl.configuration.experiment import build_physics
    from uavrl.solvers.objective import search_spec
    from uavrl.shell.resources import resolution_of

    jobs = len(c.solvers) * c.seeds
    seconds = 0.0
    for case in c.cases:
        cfg = compose("compare", [*argv, f"case={case}"])
        phys = build_physics(cfg)
        res = resolution_of(phys.curve, search_spec(phys, settings(EnvSettings, cfg.env, "env")), phys.energy)
        seconds += jobs * c.budget * res.least_seconds()
    if seconds > limits.hours * 3600:
        fit = max(1, int(c.budget * limits.hours * 3600 / seconds))
        raise ConfigError(
            f"the whole comparison ({jobs * len(c.cases)} solver jobs of compare.budget={c.budget} "
            f"evaluations) takes at least {seconds / 3600:.3g} h on this machine but limits.hours allows "
            f"{limits.hours:g} h: use compare.budget <= {fit} or fewer compare.seeds, cases or solvers"
        )
    return seconds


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


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.compare import main as _main

    sys.exit(_main())
