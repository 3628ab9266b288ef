"""The baselines, each a thin adapter to a well-kept library.

* ``cmaes``: CMA-ES from ``cma`` (ask/tell, bounds [0, 1]; restarts from random points, IPOP: each
  with a doubled population, or BIPOP: alternating that with short runs of small populations and
  steps; separable for large D; the first run from the box's centre or the configured design).
* ``de``: SciPy's ``differential_evolution``, vectorised: a population is one batched evaluation.

Methods that converge before the budget is spent restart (a new seed, CMA-ES with a doubled
population), so every optimiser uses its whole budget, as the agents do.
* ``sobol``: scrambled Sobol points from ``scipy.stats.qmc.Sobol``.
* ``random``: uniform random search (NumPy).
* ``tpe``: Optuna's TPE sampler, called from our code (ask/tell in batches).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from uavrl.optimizers.base import (
    Optimizer,
    OptimizerConfig,
    UnitObjective,
    register_optimizer,
)
from uavrl.core.settings import setting


@dataclass(frozen=True)
class CmaesConfig(OptimizerConfig):
    sigma0: float = setting(0.3, doc="initial step size (fraction of the box)", gt=0.0, le=1.0)
    popsize: int = setting(0, doc="population; 0: cma's default 4 + 3 ln D", ge=0, le=100_000, integer=True)
    max_popsize: int = setting(
        4096, doc="largest population of the restarts (each doubles it)", ge=2, le=1_000_000, integer=True
    )
    start: str = setting(
        "center",
        choices=("center", "design"),
        doc="where the first run starts: the box's centre, or the design in curve.* "
        "(restarts start at random points either way)",
    )
    separable: str = setting(
        "auto",
        choices=("auto", "on", "off"),
        doc="separable (diagonal) CMA-ES, cma's CMA_diagonal: auto is on above SEPARABLE_FROM searched parameters",
    )
    restarts: str = setting(
        "ipop",
        choices=("ipop", "bipop"),
        doc="restart policy: ipop doubles the population at each restart; bipop "
        "(Hansen 2009) alternates that with small populations and steps, "
        "giving each regime the same evaluations",
    )


@dataclass(frozen=True)
class CmaesRun:
    """One CMA-ES run of a restart policy: its regime, population and initial step (box fraction)."""

    regime: str
    popsize: int
    sigma0: float


def next_cmaes_run(
    restarts: str,
    spent: dict[str, int],
    large_popsize: int,
    default_popsize: int,
    sigma0: float,
    max_popsize: int,
    rng: np.random.Generator,
) -> CmaesRun:
    """The run after those that spent ``spent`` evaluations per regime (``large``, ``small``).

    ``large_popsize`` is the population of the last large-regime run (the first run, at the
    default population ``default_popsize``, is one). IPOP: always the large regime, population
    doubled (capped at ``max_popsize``). BIPOP (Hansen 2009, "Benchmarking a BI-population CMA-ES"):
    the regime that has spent fewer evaluations runs next; a small run draws U ~ U[0, 1] and takes
    population floor(default (large / (2 default))^(U^2)) and step sigma0 10^(-2U).
    """
    large = CmaesRun("large", min(2 * large_popsize, max_popsize), sigma0)
    if restarts == "ipop" or spent.get("small", 0) >= spent.get("large", 0):
        return large
    u = float(rng.random())
    pop = int(default_popsize * (0.5 * large_popsize / default_popsize) ** (u * u))
    return CmaesRun("small", max(pop, default_popsize), sigma0 * 10.0 ** (-2.0 * u))


SEPARABLE_FROM = 30
"""``separable: auto`` runs diagonal CMA-ES for more searched parameters than this: its covariance
learns in O(D) evaluations instead of O(D^2) (Ros & Hansen 2008)."""


@register_optimizer
class CMAES(Optimizer):
    name = "cmaes"
    Config = CmaesConfig
    library = "cma"
    imports = ("cma",)

    def run(self, f: UnitObjective) -> None:
        import cma

        c = self.config
        rng = np.random.default_rng(self.seed)
        default = c.popsize or 4 + int(3 * math.log(self.dim))  # cma's default population
        run = CmaesRun("large", default, c.sigma0)
        spent = {"large": 0, "small": 0}
        large_popsize = default
        # Our own restart loop, not cma.fmin2(..., restarts=, bipop=): the budget ends a search the
        # same way in either (f raises BudgetSpent out of the loop; there is no checkpoint to resume),
        # and fmin2 can evaluate each population as one batch (parallel_objective=f, and
        # eval_final_mean=False, else it scores every run's final mean alone, outside the batches).
        # Set up so (x0 a callable giving the box's centre first and then `rng`'s points, seed
        # seed * 1000 + 1, restarts=10**9), its IPOP asks for the same designs as this loop
        # (tests/test_restarts.py) -- until the population reaches max_popsize: fmin2 doubles it
        # without a cap. Its BIPOP is another algorithm than next_cmaes_run's: it draws U from the
        # global np.random (not this run's seeded generator: a search would depend on whatever else
        # drew from it); it draws two U per small run (one for the step 0.01^U1, one for the
        # population); its small population is default x (2^k)^(U2^2) after k large restarts, i.e.
        # up to the last large population, where Hansen's (ours) is up to half of it; it caps a
        # small run's iterations at half the large runs' evaluations over its population; it books
        # the first run as small and runs small until small has spent `bipop` x max(1, large)
        # evaluations. Replacing this loop would change every bipop result and every capped ipop one.
        for restart in range(10**9):  # until the budget is spent
            opts = {
                "bounds": [0.0, 1.0],
                "seed": int(self.seed * 1000 + restart + 1),
                "verbose": -9,
                "verb_log": 0,
                "verb_disp": 0,
                "popsize": run.popsize,
            }
            if c.separable == "on" or (c.separable == "auto" and self.dim > SEPARABLE_FROM):
                opts["CMA_diagonal"] = True
            first = self.start if c.start == "design" and self.start is not None else np.full(self.dim, 0.5)
            x0 = rng.random(self.dim) if restart else first
            es = cma.CMAEvolutionStrategy(x0, run.sigma0, opts)
            while not es.stop():
                xs = es.ask()
                values = f(np.asarray(xs))
                es.tell(xs, list(values))
            spent[run.regime] += es.countevals
            if run.regime == "large":
                large_popsize = run.popsize
            run = next_cmaes_run(c.restarts, spent, large_popsize, default, c.sigma0, c.max_popsize, rng)


@dataclass(frozen=True)
class DeConfig(OptimizerConfig):
    popsize: int = setting(15, doc="population = popsize x D (SciPy's convention)", ge=1, le=10_000, integer=True)
    mutation: float = setting(0.5, doc="differential weight F", gt=0.0, le=2.0)
    recombination: float = setting(0.7, doc="crossover probability CR", ge=0.0, le=1.0)


@register_optimizer
class DifferentialEvolution(Optimizer):
    name = "de"
    Config = DeConfig
    library = "scipy"
    imports = ("scipy.optimize",)

    def run(self, f: UnitObjective) -> None:
        from scipy.optimize import differential_evolution

        c = self.config
        for restart in range(10**9):  # a population that has collapsed onto one value restarts
            differential_evolution(
                lambda x: f(np.asarray(x).T),
                bounds=[(0.0, 1.0)] * self.dim,
                vectorized=True,
                updating="deferred",
                popsize=c.popsize,
                mutation=c.mutation,
                recombination=c.recombination,
                seed=self.seed * 1000 + restart,
                maxiter=10**9,
                tol=0.0,
                atol=0.0,
                polish=False,
            )


@register_optimizer
class Sobol(Optimizer):
    name = "sobol"
    library = "scipy"
    imports = ("scipy.stats",)

    def run(self, f: UnitObjective) -> None:
        from scipy.stats import qmc

        sampler = qmc.Sobol(d=self.dim, scramble=True, seed=self.seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # balance needs powers of 2; the budget decides
            while True:
                f(sampler.random(self.config.batch))


@register_optimizer
class RandomSearch(Optimizer):
    name = "random"
    library = "numpy"

    def run(self, f: UnitObjective) -> None:
        rng = np.random.default_rng(self.seed)
        while True:
            f(rng.random((self.config.batch, self.dim)))


@dataclass(frozen=True)
class TpeConfig(OptimizerConfig):
    startup: int = setting(16, doc="random trials before TPE models the objective", ge=1, le=100_000, integer=True)


@register_optimizer
class TPE(Optimizer):
    name = "tpe"
    Config = TpeConfig
    library = "optuna"
    imports = ("optuna",)
    extra = "optuna"

    def run(self, f: UnitObjective) -> None:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        sampler = optuna.samplers.TPESampler(seed=self.seed, n_startup_trials=self.config.startup)
        study = optuna.create_study(direction="minimize", sampler=sampler)
        while True:
            trials = [study.ask() for _ in range(self.config.batch)]
            x = np.array([[t.suggest_float(f"x{j}", 0.0, 1.0) for j in range(self.dim)] for t in trials])
            for t, v in zip(trials, f(x)):
                study.tell(t, float(v) if math.isfinite(v) else 1e30)
