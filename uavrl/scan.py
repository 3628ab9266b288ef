"""The ground truth of a problem: ``python -m uavrl.scan problem=P3b curve=oval [scan.n=61] [scan.refine=local]``.

Takes the config tree and overrides of ``uavrl.train`` (``scenario.*``, ``curve.*`` incl.
``curve.box``, ``energy.*``, ``coverage.*``, ``env.grid_n`` / ``env.dt`` (the training resolution),
``problem.*``) plus its own ``scan.*`` (:mod:`uavrl.solvers.refined_grid`): a coarse grid at the training
resolution, local refinement around the best separate points, and the best candidates re-evaluated
at the report resolution, where the optimum is chosen (:mod:`uavrl.solvers.ground_truth`). Writes into
its run folder (default ``runs/scan/<time>_<problem>_<curve>``): ``result.json`` (the schema of
``uavrl.train``: the validated best design, ``feasible``, ``on_box_edge``, the candidates,
evaluations, wall time), ``landscape.png`` (the objective over the box with the optimum, the paper's
design and the validated candidates marked), ``landscape.npz``, ``best_maps.png``, ``best_paths.png``.
An infeasible constrained problem (P4 with T_th below what the box allows) is reported as
``feasible: false`` with the least worst T_max reached and where.
"""

from __future__ import annotations

import sys

from omegaconf import DictConfig

from uavrl.shell import app
from uavrl.configuration.config import settings
from uavrl.solvers import ground_truth as solver
from uavrl.solvers.ground_truth import Job, ScanConfig, run


def prepare(cfg: DictConfig) -> Job:
    settings(ScanConfig, cfg, "")
    return solver.prepare(cfg)


ENTRY = app.Entry(
    "scan", prepare, run, may_change=solver.MAY_CHANGE, doc=__doc__, writes=solver.outputs, sections=solver.SECTIONS
)


def main(argv: list[str] | None = None) -> int:
    return app.main(ENTRY, argv)


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.scan import main as _main

    sys.exit(_main())
