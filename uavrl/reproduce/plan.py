"""The reproduction's plan: its phases, as Hydra multiruns of the project's entry points (one
command each), and the designs files they read.

Every phase is the command a user could type; :func:`commands` lists them and the report names the
one behind each table and figure; :mod:`uavrl.shell.orchestrator` validates and runs them. Jobs go to
``<dir>/jobs/<phase>/<job>`` with ``resume=auto``: a finished job is skipped, an unfinished one
resumed, so re-running the reproduction recomputes only what is missing. Launcher overrides
(``hydra/launcher=joblib``, ``hydra.launcher.*``) given to ``uavrl.reproduce`` are passed to every phase.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from uavrl.shell.orchestrator import Phase
from uavrl.reporting.paper_tables import paper_rows
from uavrl.physics import CURVES
from uavrl.reproduce.reproduce_settings import ReproduceSettings
from uavrl.shell.runs import atomic_write


def paper_csv(curve: str) -> str:
    """The paper's designs of one family as a designs CSV (header: the family's parameters)."""
    names = CURVES[curve].param_names
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for r in paper_rows():
        if r.curve == curve:
            w.writerow([repr(r.design[n]) for n in names])
    return buf.getvalue()


SOURCES = {"search": ("env",), "train": ("train", "agent"), "scan": ("scan",), "pareto": ("pareto",)}
"""The lists of overrides (``reproduce.<list>``) and the groups whose keys each gives its phases' jobs
(``reproduce.physics``: every other key)."""


def commands(s: ReproduceSettings) -> list[Phase]:
    """Every phase of the reproduction, in order."""
    jobs = Path(s.dir) / "jobs"

    def phase(name: str, entry: str, lists: tuple[str, ...], own: tuple[str, ...], what: str) -> Phase:
        given = tuple(o for n in lists for o in getattr(s, n))  # the user's lists first, the phase's own after
        return Phase(name, entry, (*given, "resume=auto", *own), what, tuple(f"reproduce.{n}" for n in lists))

    problems, curves, paper = ",".join(s.problems), ",".join(s.curves), ",".join(s.paper_curves())
    phases = [
        phase(
            "audit",
            "paper_check",
            ("physics",),
            (f"hydra.sweep.dir={jobs / 'audit'}", "hydra.sweep.subdir=all"),
            "the convention audit of every paper row",
        ),
        phase(
            "paper",
            "evaluate",
            ("physics",),
            (
                f"curve={paper}",
                f"designs={Path(s.dir) / 'inputs'}/paper_${{curve.name}}.csv",
                "max_plots=8",
                f"hydra.sweep.dir={jobs / 'paper'}",
                "hydra.sweep.subdir=${curve.name}",
            ),
            "the paper's designs at the report resolution (maps, paths)",
        ),
        phase(
            "truth",
            "scan",
            ("physics", "search", "scan"),
            (f"problem={problems}", f"hydra.sweep.dir={jobs / 'truth'}", "hydra.sweep.subdir=${problem.name}"),
            "the validated ground truth of each problem",
        ),
        phase(
            "td3",
            "train",
            ("physics", "search", "train"),
            (
                f"problem={problems}",
                "logger=none",
                f"hydra.sweep.dir={jobs / 'td3'}",
                "hydra.sweep.subdir=${problem.name}",
            ),
            "TD3 on each problem",
        ),
        phase(
            "front",
            "frontier",
            ("physics", "pareto"),
            (
                f"curve={curves}",
                "pareto.method=dense,nsga2",
                f"hydra.sweep.dir={jobs / 'front'}",
                "hydra.sweep.subdir=${curve.name}_${pareto.method}",
            ),
            "the Pareto fronts of (worst T_max, average power): dense (exact) and NSGA-II",
        ),
    ]
    for curve in s.curves:  # the front with tau searched (eq. 12/15's design space): NSGA-II
        own = [*CURVES[curve].own_names, "tau"]
        phases.append(
            phase(
                f"front_tau_{curve}",
                "frontier",
                ("physics", "pareto"),
                (
                    f"curve={curve}",
                    f"curve.search=[{','.join(own)}]",
                    "pareto.method=nsga2",
                    f"hydra.sweep.dir={jobs / 'front'}",
                    f"hydra.sweep.subdir={curve}_tau_nsga2",
                ),
                f"the NSGA-II front of {curve} with tau searched",
            )
        )
    if s.free_form:  # the free-form family's front, started at its default ring (a front from the box flies nowhere)
        phases.append(
            phase(
                "front_free",
                "frontier",
                ("physics", "pareto"),
                (
                    "curve=fourier",
                    "curve.search=[center,coef,tau]",
                    "pareto.method=nsga2",
                    "pareto.start=design",
                    f"hydra.sweep.dir={jobs / 'front'}",
                    "hydra.sweep.subdir=fourier_tau_nsga2",
                ),
                "the NSGA-II front of the free-form family (tau searched, from its default ring)",
            )
        )
    if not paper:  # no family of reproduce.curves is one the paper reports
        phases = [p for p in phases if p.name != "paper"]
    for curve, probs in s.problem_families().items():  # the paper's problems in its own design space
        own = [*CURVES[curve].own_names, "tau"]
        phases.append(
            phase(
                f"tau_{curve}",
                "optimize",
                ("physics", "search"),
                (
                    f"problem={','.join(probs)}",
                    f"curve.search=[{','.join(own)}]",
                    "optimizer=cmaes",
                    f"budget={s.tau_budget}",
                    f"hydra.sweep.dir={jobs / 'tau'}",
                    "hydra.sweep.subdir=${problem.name}",
                ),
                f"{', '.join(probs)} with tau searched ({curve}, eq. 12/15): CMA-ES",
            )
        )
    for curve, caps in s.t_th.items():
        if caps:
            phases.append(
                phase(
                    f"sweep_{curve}",
                    "train",
                    ("physics", "search", "train"),
                    (
                        "problem=P4",
                        f"curve={curve}",
                        "problem.t_th=" + ",".join(f"{c:g}" for c in caps),
                        "logger=none",
                        f"hydra.sweep.dir={jobs / 'sweep'}",
                        "hydra.sweep.subdir=${curve.name}_t${problem.t_th}",
                    ),
                    f"TD3 on P4 ({curve}) at each cap T_th of the trade-off",
                )
            )
    return phases


def restate(s: ReproduceSettings, phase: Phase, fixes: tuple[tuple[str, str], ...]) -> str | None:
    """The override of a ``reproduce.<list>`` that gives ``phase``'s jobs the fix ``fixes`` (its
    ``(key, value)`` overrides, :attr:`uavrl.core.errors.ConfigError.fixes`): the list, with each key's
    old entry replaced; None where one of them is set by the phase itself or by no list it takes."""
    lists: dict[str, list[str]] = {}
    for key, value in fixes:
        name = next((n for n, groups in SOURCES.items() if key.split(".", 1)[0] in groups), "physics")
        items = lists.setdefault(name, list(getattr(s, name)))
        last = [o for o in phase.overrides if o.split("=", 1)[0].lstrip("+~") == key]
        if f"reproduce.{name}" not in phase.sources or (last and last[-1] not in items):
            return None
        lists[name] = [o for o in items if o.split("=", 1)[0].lstrip("+~") != key] + [f"{key}={value}"]
    if len(lists) != 1:
        return None
    ((name, items),) = lists.items()
    return f"reproduce.{name}=[{','.join(repr(o) for o in items)}]"


def write_inputs(s: ReproduceSettings) -> list[Path]:
    """The designs files the ``paper`` phase evaluates (rewritten only when their content changes);
    returns the files and folders this call created (so a refused reproduction can remove them)."""
    created = [p for p in (Path(s.dir), Path(s.dir) / "inputs") if not p.exists()]
    for curve in s.paper_curves():
        path = Path(s.dir) / "inputs" / f"paper_{curve}.csv"
        text = paper_csv(curve)
        if not path.is_file():
            created.append(path)
        if not path.is_file() or path.read_text() != text:
            atomic_write(path, text)
    return created
