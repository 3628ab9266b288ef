"""Metric loggers of the training runs (``conf/logger/``): TorchRL's csv (default) and wandb, or none.

Every logger writes under the run folder; ``wandb`` runs offline unless ``logger.mode`` (or
``WANDB_MODE``) says otherwise, so nothing needs the network.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from uavrl.registry import Registry
from uavrl.settings import Settings, setting


@dataclass(frozen=True)
class LoggerConfig(Settings):
    section = "logger"

    name: str = setting("csv", doc="csv | wandb | none")


@dataclass(frozen=True)
class WandbConfig(LoggerConfig):
    project: str = setting("uavrl", doc="wandb project")
    mode: str = setting("offline", doc="wandb mode (WANDB_MODE wins when set)", choices=("offline", "online", "disabled"))
    group: str | None = setting(None, optional=True, doc="wandb group (null: <problem>_<curve>_<solver>, the experiment)")
    tags: tuple[str, ...] = setting(default_factory=tuple, doc="wandb tags beside the problem, family, solver and seed")
    csv: bool = setting(True, doc="also write the CSV metrics (metrics/scalars/*.csv) the csv logger writes")


@dataclass(frozen=True)
class RunMeta:
    """What a run tells its logger beyond the metrics: the resolved config and the experiment it is part of."""

    config: dict[str, Any]
    problem: str
    curve: str
    solver: str
    seed: int


class Fanout:
    """Several loggers as one (``log_metrics`` to each)."""

    def __init__(self, loggers: list[Any]) -> None:
        self.loggers = loggers

    def log_metrics(self, metrics: dict[str, Any], step: int | None = None) -> None:
        for lg in self.loggers:
            lg.log_metrics(metrics, step=step)


class CsvLogger:
    """TorchRL's CSVLogger: ``metrics/scalars/<name>.csv`` with ``step,value`` rows."""

    name: ClassVar[str] = "csv"
    Config: ClassVar[type[LoggerConfig]] = LoggerConfig

    @staticmethod
    def make(config: LoggerConfig, run_dir: Path, meta: RunMeta | None = None) -> Any:
        from torchrl.record.loggers import get_logger

        return get_logger("csv", logger_name=str(run_dir), experiment_name="metrics")


class WandbLogger:
    """TorchRL's wandb logger, offline unless told otherwise: the run named by its run folder, the
    resolved config, the experiment as its group, the problem, family, solver and seed as tags; the
    CSV metrics beside it (``logger.csv``)."""

    name: ClassVar[str] = "wandb"
    Config: ClassVar[type[LoggerConfig]] = WandbConfig

    @staticmethod
    def make(config: WandbConfig, run_dir: Path, meta: RunMeta | None = None) -> Any:
        from torchrl.record.loggers import get_logger

        os.environ.setdefault("WANDB_MODE", config.mode)
        run_dir = Path(run_dir)
        extra: dict[str, Any] = {"project": config.project, "dir": str(run_dir)}
        if meta is not None:
            extra.update(config=meta.config, group=config.group or f"{meta.problem}_{meta.curve}_{meta.solver}",
                         tags=[meta.problem, meta.curve, meta.solver, f"seed{meta.seed}", *config.tags])
        wandb = get_logger("wandb", logger_name=str(run_dir), experiment_name=run_dir.name, wandb_kwargs=extra)
        return Fanout([CsvLogger.make(config, run_dir), wandb]) if config.csv else wandb


class NoLogger:
    """No metrics written."""

    name: ClassVar[str] = "none"
    Config: ClassVar[type[LoggerConfig]] = LoggerConfig

    @staticmethod
    def make(config: LoggerConfig, run_dir: Path, meta: RunMeta | None = None) -> None:
        return None


LOGGERS: Registry[Any] = Registry("logger")
"""Logger class by ``logger.name``: ``csv``, ``wandb``, ``none``."""
for _cls in (CsvLogger, WandbLogger, NoLogger):
    LOGGERS.register(_cls)


def truncate_csv_logs(run_dir: Path, step: int) -> None:
    """Drop metric rows logged after ``step`` (not checkpointed) and any half-written last row, so
    that no step repeats after a resume. A linked CSV is refused, never rewritten through."""
    from uavrl.runs import atomic_write, refuse_link

    for f in (run_dir / "metrics" / "scalars").rglob("*.csv"):
        refuse_link(f)
        keep = []
        for row in f.read_text().split("\n"):
            first = row.split(",")[0]
            try:
                if row.count(",") == 1 and float(first) <= step:
                    keep.append(row)
            except ValueError:
                continue
        atomic_write(f, "".join(r + "\n" for r in keep))
