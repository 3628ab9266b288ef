"""Optimiser baselines: ``python -m uavrl.optimize optimizer=cmaes problem=P1 [budget=2000] [seed=0]``.

Runs one optimiser (``conf/optimizer/``: cmaes, de, sobol, random, tpe; :mod:`uavrl.optimizers`) on
the problem's objective at the training resolution (``env.grid_n``, ``env.dt``) through the objective
function the environment uses, for exactly ``budget`` objective evaluations, then re-evaluates the
best ``validate`` designs at the report resolution (``coverage.*``) and writes ``result.json`` in the
schema of ``uavrl.train`` and ``uavrl.scan`` (plus ``convergence.png``: the best so far in the
problem's order against objective evaluations, as ``uavrl.train`` draws it; ``best_maps.png``,
``best_paths.png``) into its run folder (default
``runs/optimize/<time>_<problem>_<curve>_<optimizer>_s<seed>``). An interrupted run restarts from
scratch on ``resume=`` (the optimisers keep no checkpoint).
"""

from __future__ import annotations

import sys

from omegaconf import DictConfig

from uavrl.shell import app
from uavrl.configuration.config import settings
from uavrl.solvers import baseline
from uavrl.solvers.baseline import OptimizeConfig, Job, run


def prepare(cfg: DictConfig) -> Job:
    settings(OptimizeConfig, cfg, "")
    return baseline.prepare(cfg)


ENTRY = app.Entry(
    "optimize",
    prepare,
    run,
    may_change=baseline.MAY_CHANGE,
    doc=__doc__,
    writes=baseline.outputs,
    sections=baseline.SECTIONS,
)


def main(argv: list[str] | None = None) -> int:
    return app.main(ENTRY, argv)


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.optimize import main as _main

    sys.exit(_main())
