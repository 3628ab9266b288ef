"""The Pareto front of (worst T_max, average power): ``python -m uavrl.frontier curve=spiral [pareto.method=nsga2]``.

``pareto.method=dense`` evaluates every design of a ``pareto.n``-point-per-parameter grid over
``curve.box`` at the report resolution (``coverage.*``) and keeps the non-dominated ones (the exact
front of that sample); ``pareto.method=nsga2`` runs pymoo's NSGA-II on the same batched evaluation
for ``pareto.evaluations`` evaluations (:mod:`uavrl.solvers.front`). Writes ``points.npz`` (every evaluated
design: ``params``, ``tmax_s``, ``power_w``, and ``front``, the indices of the front), ``front.json``
and ``front.png`` into its run folder (default ``runs/frontier/<time>_<curve>_<method>``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import DictConfig

from uavrl import app
from uavrl.config import settings
from uavrl.experiment import CurveConfig, build_physics, seed_setting
from uavrl.solvers.front import FrontPlan as Plan
from uavrl.solvers.front import compute_front, front_plan
from uavrl.physics.coverage import window_length
from uavrl.resources import FIGURE_BYTES, RUN_FILES_BYTES, Outputs
from uavrl.runs import RunFolder


@dataclass(frozen=True)
class FrontierConfig(CurveConfig):
    """``conf/frontier.yaml``: its own keys (the groups are validated by their own classes)."""

    pareto: Any = None
    seed: int = seed_setting()


def prepare(cfg: DictConfig) -> Plan:
    root = settings(FrontierConfig, cfg, "")
    return front_plan(cfg, build_physics(cfg), root.seed)


FRONT_POINT_BYTES = 512
"""One design of the front in front.json (its parameters, T_max and power), with slack."""


def outputs(plan: Plan) -> Outputs:
    """points.npz (every evaluated design's parameters, T_max, power and front index, float64), front.json
    (every design at most on the front), front.png and the run's files."""
    per_design = 8.0 * (plan.phys.curve.dim + 3) + FRONT_POINT_BYTES
    return Outputs(plan.total * per_design + FIGURE_BYTES + RUN_FILES_BYTES, plan.limits,
                   f"the {plan.pareto.method} front ({plan.total} designs)",
                   "use a smaller pareto.n / pareto.evaluations", 1)


def run(plan: Plan, folder: RunFolder, resumed: bool) -> int:
    from uavrl.progress import progress_bar

    p, s = plan.phys, plan.pareto
    with progress_bar(total=plan.total, desc=f"{s.method} front {p.curve.name}", unit="design") as bar:
        points = compute_front(plan, bar.update)
    front = points.front()
    folder.write_npz("points.npz", params=points.params, tmax_s=points.tmax_s, power_w=points.power_w, front=front,
                     param_names=np.array(p.curve.param_names))
    names = p.curve.param_names
    folder.write_json("front.json", {
        "curve": p.curve.name, "method": s.method, "evaluations": int(points.params.shape[0]),
        "searched": list(p.space.names),
        "window_s": window_length(p.curve, p.coverage, p.extremes()),
        "report_resolution": {"grid_n": p.coverage.grid_n, "dt_s": p.coverage.dt},
        "front": [{**{n: float(points.params[i, j]) for j, n in enumerate(names)},
                   "tmax_worst_s": float(points.tmax_s[i]), "avg_power_w": float(points.power_w[i])} for i in front],
    })
    plot_front(folder.file("front.png"), p.curve.name, s.method, points, front)
    print(f"{s.method} front of {p.curve.name}: {len(front)} non-dominated of {points.params.shape[0]} designs")
    return 0


def plot_front(path: Any, curve: str, method: str, points: Any, front: np.ndarray) -> None:
    from uavrl.plots import plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    ok = np.isfinite(points.power_w)
    ax.scatter(points.tmax_s[ok], points.power_w[ok], s=4, c="0.75", label="evaluated designs")
    ax.step(points.tmax_s[front], points.power_w[front], where="post", color="C3", lw=1.5, marker="o", ms=3,
            label="Pareto front")
    ax.set_yscale("log")
    ax.set_xlabel("worst T_max over the cell [s]")
    ax.set_ylabel("average power [W]")
    ax.set_title(f"{curve}: {method} ({points.params.shape[0]} designs, report resolution)", fontsize=10)
    ax.legend(fontsize=8)
    from uavrl.plots import save_figure

    save_figure(fig, path)
    plt.close(fig)


ENTRY = app.Entry("frontier", prepare, run, may_change=("limits", "pareto.batch"), doc=__doc__,
                  outputs=("front.json", "points.npz"), writes=outputs, sections=("pareto", "limits"))


def main(argv: list[str] | None = None) -> int:
    return app.main(ENTRY, argv)


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.frontier import main as _main

    sys.exit(_main())
