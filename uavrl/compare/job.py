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
from typing import Any

from omegaconf import DictConfig

from uavrl.shell import app
from uavrl.configuration.config import settings
from uavrl.shell.runs import RunFolder
from uavrl.solvers import baseline, ground_truth, training
from uavrl.solvers.common import SEARCH_SECTIONS
from uavrl.compare.settings import KINDS, CompareConfig, CompareSettings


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
    may_change=tuple(sorted({*training.MAY_CHANGE, *baseline.MAY_CHANGE, *ground_truth.MAY_CHANGE})),
    doc=__doc__,
    check_resumable=training.check_resumable,
    continues_alone=False,
    writes=job_outputs,
    sections=("compare", *SEARCH_SECTIONS),
)
