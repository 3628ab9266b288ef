"""The comparison's settings: ``compare.*``, ``solver.*`` and the root config of its jobs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


from uavrl.core.errors import ConfigError, check_choice, check_once
from uavrl.configuration.experiment import CaseSettings
from uavrl.core.settings import Settings, setting
from uavrl.solvers import baseline, ground_truth, training
from uavrl.solvers.training import TrainConfig
from uavrl.solvers.baseline import OptimizeConfig


KINDS = {"agent": training, "optimizer": baseline, "scan": ground_truth}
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
