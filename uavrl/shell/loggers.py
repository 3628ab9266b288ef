"""Metric loggers of the training runs (``conf/logger/``): TorchRL's csv (default), wandb and
tensorboard, or none.

``logger=`` selects one (``logger=wandb``) or several at once (``logger=[csv,wandb]``, Hydra's list
of a config group): each option's settings sit under its own name (``logger.wandb.project``; the
option's ``# @package logger.<name>`` header), so a list composes them side by side, and
:func:`chosen` reads the names selected from the composed ``logger`` node. Every logger writes
under the run folder; ``wandb`` runs offline unless ``logger.wandb.mode`` (or ``WANDB_MODE``) says
otherwise, so nothing needs the network.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from uavrl.core.errors import ConfigError, check_choice
from uavrl.core.lazy import require
from uavrl.core.registry import Registry
from uavrl.core.settings import Settings, setting


@dataclass(frozen=True)
class LoggerConfig(Settings):
    """A logger's own settings (``logger.<name>.*``): none for csv and none."""

    section = "logger"


@dataclass(frozen=True)
class WandbConfig(LoggerConfig):
    section = "logger.wandb"

    project: str = setting("uavrl", doc="wandb project")
    mode: str = setting(
        "offline", doc="wandb mode (WANDB_MODE wins when set)", choices=("offline", "online", "disabled")
    )
    group: str | None = setting(
        None, optional=True, doc="wandb group (null: <case> or <problem>_<curve>, then _<solver>: the experiment)"
    )
    tags: tuple[str, ...] = setting(
        default_factory=tuple, doc="wandb tags beside the case, problem, family, solver and seed"
    )
    csv: bool = setting(
        True,
        doc="also write the CSV metrics (metrics/scalars/*.csv) the csv logger writes "
        "(once, when logger=[csv,wandb] lists it too)",
    )


@dataclass(frozen=True)
class RunMeta:
    """What a run tells its logger beyond the metrics: the resolved config and the experiment it is part of."""

    config: dict[str, Any]
    problem: str
    curve: str
    solver: str
    seed: int
    case: str | None = None
    """The case (``case=``, conf/case/) the run is an instance of, if any."""

    def group(self, given: str | None = None) -> str:
        """The experiment the run is part of: ``given``, else ``<case>_<solver>`` (``<problem>_<curve>_<solver>``
        without a case): what runs of other seeds share."""
        return given or f"{self.case or f'{self.problem}_{self.curve}'}_{self.solver}"

    def tags(self, extra: tuple[str, ...] = ()) -> list[str]:
        """The case (if any), problem, family, solver and seed, then ``extra``."""
        return [*([self.case] if self.case else []), self.problem, self.curve, self.solver, f"seed{self.seed}", *extra]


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
    requires: ClassVar[tuple[str, str]] = ("wandb", "wandb")
    """The optional package it needs and the extra that installs it (pyproject.toml)."""

    @staticmethod
    def make(config: WandbConfig, run_dir: Path, meta: RunMeta | None = None) -> Any:
        from torchrl.record.loggers import get_logger

        os.environ.setdefault("WANDB_MODE", config.mode)
        run_dir = Path(run_dir)
        extra: dict[str, Any] = {"project": config.project, "dir": str(run_dir)}
        if meta is not None:
            extra.update(config=meta.config, group=meta.group(config.group), tags=meta.tags(config.tags))
        wandb = get_logger("wandb", logger_name=str(run_dir), experiment_name=run_dir.name, wandb_kwargs=extra)
        return Fanout([CsvLogger.make(config, run_dir), wandb]) if config.csv else wandb


class TensorboardLogger:
    """TorchRL's tensorboard logger (``torch.utils.tensorboard.SummaryWriter``): the event file
    ``tensorboard/events.out.tfevents.*`` under the run folder, the same tags and steps as the CSV
    metrics (``train/reward`` at each frame count), flushed after every row (an interrupted run
    loses none); the run's folder, experiment and tags (as wandb's group and tags) and its resolved
    config as the text summaries ``run`` and ``config``."""

    name: ClassVar[str] = "tensorboard"
    Config: ClassVar[type[LoggerConfig]] = LoggerConfig
    requires: ClassVar[tuple[str, str]] = ("tensorboard", "tensorboard")
    """The optional package it needs and the extra that installs it (pyproject.toml)."""
    folder: ClassVar[str] = "tensorboard"
    """Where under the run folder the event files go (``tensorboard --logdir runs/train`` lists every run)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    @classmethod
    def make(cls, config: LoggerConfig, run_dir: Path, meta: RunMeta | None = None) -> TensorboardLogger:
        import yaml
        from torchrl.record.loggers import get_logger

        run_dir = Path(run_dir)
        inner = get_logger("tensorboard", logger_name=str(run_dir), experiment_name=cls.folder)
        if meta is not None:
            writer = inner.experiment
            writer.add_text(
                "run",
                f"run folder `{run_dir.name}`, experiment `{meta.group()}`, tags "
                f"{', '.join(f'`{t}`' for t in meta.tags())}",
                global_step=0,
            )
            text = yaml.safe_dump(meta.config, sort_keys=False)
            writer.add_text("config", "".join(f"    {line}\n" for line in text.splitlines()), global_step=0)
            writer.flush()
        return cls(inner)

    def log_metrics(self, metrics: dict[str, Any], step: int | None = None) -> None:
        self.inner.log_metrics(metrics, step=step)
        self.inner.experiment.flush()

    @classmethod
    def purge_after(cls, run_dir: Path, step: int) -> None:
        """Hide the events logged after ``step`` (not checkpointed) from TensorBoard: the writer's own
        ``purge_step`` mark (a START session event at ``step + 1``), in a new event file of the run's
        folder, which readers apply to the files before it. Nothing is written where the run logged
        no events."""
        from uavrl.core.lazy import installed

        folder = Path(run_dir) / cls.folder
        if not installed("tensorboard") or not any(folder.glob("events.out.tfevents.*")):
            return
        from torch.utils.tensorboard import SummaryWriter

        SummaryWriter(log_dir=str(folder), purge_step=step + 1).close()


class NoLogger:
    """No metrics written."""

    name: ClassVar[str] = "none"
    Config: ClassVar[type[LoggerConfig]] = LoggerConfig

    @staticmethod
    def make(config: LoggerConfig, run_dir: Path, meta: RunMeta | None = None) -> None:
        return None


LOGGERS: Registry[Any] = Registry("logger")
"""Logger class by its option's name (``logger=<name>``): ``csv``, ``wandb``, ``tensorboard``, ``none``."""
for _cls in (CsvLogger, WandbLogger, TensorboardLogger, NoLogger):
    LOGGERS.register(_cls)


def chosen(node: Any) -> dict[str, LoggerConfig]:
    """The loggers a composed ``logger`` node selects, in the order given, each with its settings
    (``logger.<name>.*``, range-checked); ``none`` selects no logger and is refused beside others.
    ConfigError (one line naming the choices) for a name no logger registered."""
    from omegaconf import DictConfig, OmegaConf

    from uavrl.configuration.config import settings

    if isinstance(node, DictConfig) and isinstance(node.get("name"), str):
        # a run folder written before logger lists (logger.name and that logger's keys beside it)
        legacy = OmegaConf.to_container(node, resolve=True)
        node = OmegaConf.create({legacy.pop("name"): legacy})
    if not isinstance(node, DictConfig) or len(node) == 0:
        raise ConfigError(
            f"logger: no logger selected: allowed logger=<name> or logger=[<name>,...] of {', '.join(LOGGERS)}"
        )
    names = [str(k) for k in node.keys()]
    for name in names:
        check_choice("logger", name, LOGGERS)
    if "none" in names and len(names) > 1:
        rest = [n for n in names if n != "none"]
        raise ConfigError(
            f"logger=[{','.join(names)}]: none selects no logger and cannot be listed with others: "
            f"use logger=none or logger=[{','.join(rest)}]"
        )
    for name in names:
        needs = getattr(LOGGERS[name], "requires", None)
        if needs is not None:
            require(*needs, f"logger={name}")
    return {name: settings(LOGGERS[name].Config, node[name], f"logger.{name}") for name in names}


def make_loggers(configs: dict[str, LoggerConfig], run_dir: Path, meta: RunMeta | None = None) -> Any:
    """One logger for the selected ``configs`` (:func:`chosen`): None when none logs, the one, or a
    :class:`Fanout` of several. With ``csv`` listed beside ``wandb``, the CSV metrics are written once
    (by the csv logger; wandb's ``logger.wandb.csv`` is then moot)."""
    made = []
    for name, config in configs.items():
        if isinstance(config, WandbConfig) and config.csv and "csv" in configs:
            config = dataclasses.replace(config, csv=False)
        lg = LOGGERS[name].make(config, run_dir, meta)
        if lg is not None:
            made.append(lg)
    if not made:
        return None
    return made[0] if len(made) == 1 else Fanout(made)


def truncate_csv_logs(run_dir: Path, step: int) -> None:
    """Drop metric rows logged after ``step`` (not checkpointed) and any half-written last row, so
    that no step repeats after a resume (and hide the TensorBoard events after it,
    :meth:`TensorboardLogger.purge_after`). A linked CSV is refused, never rewritten through."""
    from uavrl.shell.runs import atomic_write, refuse_link

    TensorboardLogger.purge_after(run_dir, step)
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
