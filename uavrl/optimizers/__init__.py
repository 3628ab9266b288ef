"""Optimiser baselines from well-kept libraries: one adapter each, registered by ``optimizer.name``.

``cmaes`` (cma), ``de`` (scipy.optimize.differential_evolution), ``sobol`` (scipy.stats.qmc),
``random`` (NumPy) and ``tpe`` (optuna); see :mod:`uavrl.optimizers.library`.
"""

from uavrl.optimizers.base import (
    OPTIMIZERS,
    Optimizer,
    OptimizerConfig,
    make_optimizer,
    register_optimizer,
)
from uavrl.optimizers.library import (
    CMAES,
    TPE,
    DifferentialEvolution,
    RandomSearch,
    Sobol,
)

__all__ = [
    "CMAES",
    "OPTIMIZERS",
    "TPE",
    "DifferentialEvolution",
    "Optimizer",
    "OptimizerConfig",
    "RandomSearch",
    "Sobol",
    "make_optimizer",
    "register_optimizer",
]
