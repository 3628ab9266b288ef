"""The Pareto front of (worst T_max, average power): ``python -m uavrl.frontier curve=spiral [pareto.method=nsga2]``.

``pareto.method=dense`` evaluates every design of a ``pareto.n``-point-per-parameter grid over
``curve.box`` at the report resolution (``coverage.*``) and keeps the non-dominated ones (the exact
front of that sample); ``pareto.method=nsga2`` runs pymoo's NSGA-II on the same batched evaluation
for ``pareto.evaluations`` evaluations (:mod:`uavrl.solvers.front`). Writes ``points.npz`` (every evaluated
design: ``params``, ``tmax_s``, ``power_w``, and ``front``, the indices of the front), ``front.json``
and ``front.png`` into its run folder (default ``runs/frontier/<time>_<curve>_<method>``).

With a problem (``case=<name>``, conf/case/, which also sets the family, the scenario and the curve
settings; or ``problem=<name>``) the front designs are scored by that problem (at the same report
resolution, :func:`uavrl.reporting.results.validate`) and its answer on the front, the front design best by
the problem's order (P4: the cheapest meeting the cap T_th on the worst T_max; P1: the cheapest;
P3a: the least worst T_max), is said on stdout, written as ``front.json``'s ``problem`` and starred
in ``front.png``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from omegaconf import DictConfig

from uavrl.shell import app
from uavrl.configuration.config import settings
from uavrl.configuration.experiment import build_physics, seed_setting
from uavrl.solvers.front import FrontJob, Points, compute_front, front_job
from uavrl.physics.coverage import window_length
from uavrl.shell.resources import FIGURE_BYTES, RUN_FILES_BYTES, Outputs
from uavrl.shell.runs import RunFolder
from uavrl.reporting.verdicts import PosedConfig, posed_problem, problem_words, verdict

if TYPE_CHECKING:
    from uavrl.problems import Problem


@dataclass(frozen=True)
class FrontierConfig(PosedConfig):
    """``conf/frontier.yaml``: its own keys (the groups are validated by their own classes)."""

    pareto: Any = None
    seed: int = seed_setting()


@dataclass
class Job:
    """The front to compute and the problem posed on it (``case=``, ``problem=``; None: none)."""

    front: FrontJob
    problem: Problem | None = None
    label: str = ""
    """What the summary calls the case (its label), if any."""


def prepare(cfg: DictConfig) -> Job:
    root = settings(FrontierConfig, cfg, "")
    problem = posed_problem(cfg)
    label = f"{root.case.label or root.case.name}: " if root.case is not None else ""
    return Job(front_job(cfg, build_physics(cfg), root.seed), problem, label)


FRONT_POINT_BYTES = 512
"""One design of the front in front.json (its parameters, T_max and power), with slack."""


def outputs(job: Job) -> Outputs:
    """points.npz (every evaluated design's parameters, T_max, power and front index, float64), front.json
    (every design at most on the front), front.png and the run's files."""
    f = job.front
    per_design = 8.0 * (f.phys.curve.dim + 3) + FRONT_POINT_BYTES
    return Outputs(
        f.total * per_design + FIGURE_BYTES + RUN_FILES_BYTES,
        f.limits,
        f"the {f.pareto.method} front ({f.total} designs)",
        "use a smaller pareto.n / pareto.evaluations",
        1,
    )


def run(job: Job, folder: RunFolder, resumed: bool) -> int:
    from uavrl.core.progress import progress_bar

    p, s = job.front.phys, job.front.pareto
    with progress_bar(total=job.front.total, desc=f"{s.method} front {p.curve.name}", unit="design") as bar:
        points = compute_front(job.front, bar.update)
    front = points.front()
    folder.write_npz(
        "points.npz",
        params=points.params,
        tmax_s=points.tmax_s,
        power_w=points.power_w,
        front=front,
        param_names=np.array(p.curve.param_names),
    )
    names = p.curve.param_names
    answer = None if job.problem is None else answer_on_front(job, points, front)
    folder.write_json(
        "front.json",
        {
            "curve": p.curve.name,
            "method": s.method,
            "evaluations": int(points.params.shape[0]),
            "searched": list(p.space.names),
            "window_s": window_length(p.curve, p.coverage, p.extremes()),
            "report_resolution": {"grid_n": p.coverage.grid_n, "dt_s": p.coverage.dt},
            "front": [
                {
                    **{n: float(points.params[i, j]) for j, n in enumerate(names)},
                    "tmax_worst_s": float(points.tmax_s[i]),
                    "avg_power_w": float(points.power_w[i]),
                }
                for i in front
            ],
            **({} if answer is None else {"problem": answer}),
        },
    )
    plot_front(folder.file("front.png"), p.curve.name, s.method, points, front, answer)
    print(f"{s.method} front of {p.curve.name}: {len(front)} non-dominated of {points.params.shape[0]} designs")
    if job.problem is not None and answer is not None:
        print(answer_line(job, answer))
    return 0


def answer_on_front(job: Job, points: Points, front: np.ndarray) -> dict[str, Any] | None:
    """The posed problem's answer on the front: every front design scored by the problem at the
    front's resolution (:func:`uavrl.reporting.results.validate`) and the best by its order (P4: the cheapest
    meeting its cap), as ``{problem settings..., "design": {...}, "objective", "feasible", ...,
    "feasible_on_front"}``; None for an empty front."""
    from uavrl.problems import Candidate
    from uavrl.reporting.results import validate

    problem, p = job.problem, job.front.phys
    assert problem is not None
    if not len(front):
        return None
    val = validate(p, problem, [Candidate([float(x) for x in points.params[i]], {}, 0) for i in front], job.front.spec)
    best = val.best
    design = {n: float(val.ev.params[best, j]) for j, n in enumerate(p.curve.param_names)}
    row = {
        "tmax_worst_s": float(val.scores["tmax_worst_s"][best]),
        "avg_power_w": float(val.scores["avg_power_w"][best]),
    }
    return {
        **verdict(problem, val.scores, best, row),
        "design": design,
        **row,
        "feasible_on_front": int(val.scores["feasible"].sum()),
    }


def answer_line(job: Job, answer: dict[str, Any]) -> str:
    """The summary line of the posed problem's answer on the front."""
    problem = job.problem
    assert problem is not None
    design = ", ".join(f"{n}={v:.6g}" for n, v in answer["design"].items())
    if answer["feasible"]:
        head = f"its answer on the front (the best of its {answer['feasible_on_front']} feasible front design(s))"
    else:
        head = "no front design is feasible; the closest by its order"
    return (
        f"{job.label}problem {problem_words(problem)}: {head}: {design}: objective {answer['objective']:.6g} "
        f"{problem.unit} (worst T_max {answer['tmax_worst_s']:.6g} s, average power {answer['avg_power_w']:.6g} W)"
    )


def plot_front(
    path: Any, curve: str, method: str, points: Any, front: np.ndarray, answer: dict[str, Any] | None = None
) -> None:
    from uavrl.reporting.plots import plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    ok = np.isfinite(points.power_w)
    ax.scatter(points.tmax_s[ok], points.power_w[ok], s=4, c="0.75", label="evaluated designs")
    ax.step(
        points.tmax_s[front],
        points.power_w[front],
        where="post",
        color="C3",
        lw=1.5,
        marker="o",
        ms=3,
        label="Pareto front",
    )
    if answer is not None:
        what = "answer" if answer["feasible"] else "closest (none feasible)"
        ax.scatter(
            [answer["tmax_worst_s"]],
            [answer["avg_power_w"]],
            marker="*",
            s=160,
            c="C0",
            edgecolors="k",
            zorder=3,
            label=f"{answer['name']}'s {what}: {answer['objective']:.4g} {answer['objective_unit']}",
        )
    ax.set_yscale("log")
    ax.set_xlabel("worst T_max over the cell [s]")
    ax.set_ylabel("average power [W]")
    ax.set_title(f"{curve}: {method} ({points.params.shape[0]} designs, report resolution)", fontsize=10)
    ax.legend(fontsize=8)
    from uavrl.reporting.plots import save_figure

    save_figure(fig, path)
    plt.close(fig)


ENTRY = app.Entry(
    "frontier",
    prepare,
    run,
    may_change=("limits", "pareto.batch"),
    doc=__doc__,
    outputs=("front.json", "points.npz"),
    writes=outputs,
    sections=("problem", "pareto", "limits"),
)


def main(argv: list[str] | None = None) -> int:
    return app.main(ENTRY, argv)


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.frontier import main as _main

    sys.exit(_main())
