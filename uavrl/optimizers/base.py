"""What an optimiser baseline is: a small adapter from a library's ask/tell loop to one objective.

An optimiser is one :class:`Optimizer` subclass (registered with :func:`register_optimizer`) plus one
YAML in ``conf/optimizer/``. It searches the unit cube [0, 1]^D (the box, normalised) and calls
``f(x)`` with a batch ``x`` of shape (M, D); ``f`` maps the batch into the box, scores it through the
shared :class:`~uavrl.solvers.objective.Objective` (the same evaluations the environment makes, counted the
same way, seen by the same tracker) and returns the number the agents' reward penalises (the
problem's reward objective: power, worst T_max, or P4's penalised power), a finite float per row.
When the budget is spent ``f`` raises :class:`~uavrl.solvers.objective.BudgetSpent`, which ends the search.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar, TypeVar

import numpy as np

from uavrl.core.registry import Registry
from uavrl.core.settings import Settings, setting

UnitObjective = Callable[[np.ndarray], np.ndarray]
"""(M, D) points of the unit cube -> (M,) finite objective values (smaller is better)."""


@dataclass(frozen=True)
class OptimizerConfig(Settings):
    section = "optimizer"

    name: str = setting("random", doc="which optimiser: a key of uavrl.optimizers.OPTIMIZERS")
    batch: int = setting(
        16, doc="designs per batched evaluation (where the method chooses it)", ge=1, le=65_536, integer=True
    )


class Optimizer(ABC):
    """One baseline optimiser (see the module docstring)."""

    name: ClassVar[str]
    Config: ClassVar[type[OptimizerConfig]] = OptimizerConfig
    library: ClassVar[str] = ""
    imports: ClassVar[tuple[str, ...]] = ()
    """Modules a run imports when it starts (timed for the run's expected time, :mod:`uavrl.shell.estimates`)."""
    extra: ClassVar[str] = ""
    """The pyproject extra that installs ``imports[0]`` when it is an optional package (``optuna``);
    empty: a package every install has."""

    start: np.ndarray | None = None
    """The design in ``curve.*`` as a point of the unit cube (D,), for a method that can start from
    it (set by the solver; None: unknown)."""

    def __init__(self, config: OptimizerConfig, dim: int, seed: int) -> None:
        self.config = config
        self.dim = dim
        self.seed = seed

    @abstractmethod
    def run(self, f: UnitObjective) -> None:
        """Search until ``f`` raises BudgetSpent (or the method has nothing left to try)."""


OPTIMIZERS: Registry[type[Optimizer]] = Registry("optimizer")
"""Optimiser class by ``optimizer.name``. Built-in: cmaes, de, sobol, random, tpe."""

OptimizerClass = TypeVar("OptimizerClass", bound=type[Optimizer])


def register_optimizer(cls: OptimizerClass) -> OptimizerClass:
    """Class decorator: make an :class:`Optimizer` subclass selectable as ``optimizer=<cls.name>``."""
    return OPTIMIZERS.register(cls)


def make_optimizer(config: OptimizerConfig, dim: int, seed: int, start: np.ndarray | None = None) -> Optimizer:
    """The optimiser ``optimizer.name`` for a D = ``dim`` unit cube, knowing the design ``start`` there."""
    opt = OPTIMIZERS.choose(config.name, "optimizer.name")(config, dim, seed)
    opt.start = start
    return opt
