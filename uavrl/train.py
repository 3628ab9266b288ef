"""Train an agent on a problem: ``python -m uavrl.train problem=P4 curve=spiral [agent=ddpg] [train=quick]``.

Builds the physics, the problem and the shared objective; the environment (TorchRL ``StepCounter``
and ``RewardSum``, ``env.num_workers`` processes), the agent (``uavrl.agents``), the collector, the
replay buffer and the update step; then collects and updates (:mod:`uavrl.solvers.training`, which reads
like TorchRL's ``sota-implementations/td3/td3.py``). Every evaluated design is tracked from the
collected data; at the end the best few are re-evaluated at the report resolution. Writes into the
run folder: ``config.yaml``, ``run.json``, the logger's metrics (``metrics/``),
``checkpoints/last.pt``, ``result.json``, ``convergence.png`` (the best so far against objective
evaluations in the problem's order, as ``uavrl.optimize`` draws it), ``learning_curve.png`` (episode
rewards, the greedy episodes' objective, the losses and feasibility against frames),
``best_maps.png``, ``best_paths.png``. SIGINT / SIGTERM save a checkpoint and exit (130 / 143); ``resume=<run folder>``
continues it, and may raise ``train.total_frames`` or change ``coverage.*`` (the report),
``logger.*`` and ``limits.*``.
"""

from __future__ import annotations

import sys

from omegaconf import DictConfig

from uavrl.shell import app
from uavrl.configuration.config import settings
from uavrl.solvers import training
from uavrl.solvers.training import Job, TrainConfig, run


def prepare(cfg: DictConfig) -> Job:
    """Validate the whole config (every group, every rule across groups, the resources)."""
    settings(TrainConfig, cfg, "")
    return training.prepare(cfg)


ENTRY = app.Entry(
    "train",
    prepare,
    run,
    may_change=training.MAY_CHANGE,
    doc=__doc__,
    check_resumable=training.check_resumable,
    writes=training.outputs,
    sections=training.SECTIONS,
)


def main(argv: list[str] | None = None) -> int:
    return app.main(ENTRY, argv)


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.train import main as _main

    sys.exit(_main())
