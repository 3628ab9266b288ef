"""``reproduce.*``: what the reproduction runs and where (``conf/reproduce/``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from uavrl.errors import ConfigError
from uavrl.settings import Settings, setting


def _strings(key: str, values: Any) -> tuple[str, ...]:
    if isinstance(values, str) or not all(isinstance(v, str) for v in values):
        raise ConfigError(f"{key}={values!r}: allowed a list of override strings such as ['coverage.dt=0.5']")
    return tuple(values)


@dataclass(frozen=True)
class ReproduceSettings(Settings):
    section = "reproduce"

    name: str = setting("default", doc="the preset's name")
    dir: str = setting("runs/reproduce", doc="folder of the jobs and of REPORT.md, report.html, report.json")
    problems: tuple[str, ...] = setting(default_factory=lambda: ("P1", "P2", "P3a", "P3b", "P4"),
                                        doc="problems whose ground truth and TD3 run are reported")
    t_th_spiral: tuple[float, ...] = setting(default_factory=lambda: (40.0, 60.0, 100.0, 200.0),
                                             doc="P4 caps (s) of the trade-off sweep on spirals (TD3 runs)")
    t_th_oval: tuple[float, ...] = setting(default_factory=lambda: (2.0, 5.0, 20.0),
                                           doc="P4 caps (s) of the trade-off sweep on ovals (TD3 runs)")
    physics: tuple[str, ...] = setting(default_factory=tuple, doc="overrides for every job (scenario.*, coverage.*, ...)")
    search: tuple[str, ...] = setting(default_factory=tuple, doc="overrides for the searching jobs (env.*)")
    train: tuple[str, ...] = setting(default_factory=tuple, doc="overrides for the TD3 jobs (train.*, agent.*)")
    scan: tuple[str, ...] = setting(default_factory=tuple, doc="overrides for the ground-truth jobs (scan.*)")
    pareto: tuple[str, ...] = setting(default_factory=tuple, doc="overrides for the front jobs (pareto.*)")
    phases: tuple[str, ...] = setting(default_factory=tuple, doc="phases to run (empty: all): audit, paper, truth, "
                                                                 "td3, front, sweep_spiral, sweep_oval")

    def check(self) -> None:
        for key in ("physics", "search", "train", "scan", "pareto", "phases"):
            object.__setattr__(self, key, _strings(f"reproduce.{key}", getattr(self, key)))
        for key in ("physics", "search", "train", "scan", "pareto"):
            for o in getattr(self, key):
                if o.split("=", 1)[0].lstrip("+~") in ("resume", "hydra.sweep.dir", "hydra.sweep.subdir"):
                    raise ConfigError(f"reproduce.{key}: {o!r}: the reproduction sets {o.split('=', 1)[0]} on every "
                                      "job itself (its jobs resume with resume=auto): leave it out")
        for key in ("t_th_spiral", "t_th_oval"):
            vals = tuple(float(v) for v in getattr(self, key))
            if any(not v >= 0 for v in vals):
                raise ConfigError(f"reproduce.{key}={list(vals)}: allowed caps >= 0 (s)")
            object.__setattr__(self, key, vals)
        known = ("audit", "paper", "truth", "td3", "front", "sweep_spiral", "sweep_oval")
        for ph in self.phases:
            if ph not in known:
                raise ConfigError(f"reproduce.phases: {ph!r} is not a phase: allowed {', '.join(known)}")
        probs = tuple(getattr(self, "problems"))
        if not probs:
            raise ConfigError("reproduce.problems=[]: allowed a non-empty list of P1, P2, P3a, P3b, P4")
        object.__setattr__(self, "problems", probs)


@dataclass(frozen=True)
class ReproduceConfig(Settings):
    """``conf/reproduce.yaml``."""

    reproduce: Any = None
    only_assemble: bool = setting(False, doc="assemble the report from reproduce.dir without running jobs")
