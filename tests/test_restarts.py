"""CMA-ES restart policies (issue 14, item 7): IPOP doubles the population; BIPOP (Hansen 2009)
alternates that with small populations and steps, giving each regime the same evaluations."""

import math

import numpy as np
import pytest

from uavrl.solvers.objective import BudgetSpent
from uavrl.optimizers import make_optimizer
from uavrl.optimizers.library import CmaesConfig, CmaesRun, next_cmaes_run


class FixedU:
    """A generator stub whose every draw is ``u``."""

    def __init__(self, u: float) -> None:
        self.u = u

    def random(self) -> float:
        return self.u


def test_ipop_always_doubles_the_population_up_to_its_cap():
    for spent in ({"large": 10, "small": 0}, {"large": 0, "small": 10}):
        assert next_cmaes_run("ipop", spent, 24, 12, 0.3, 4096, FixedU(0.5)) == CmaesRun("large", 48, 0.3)
    assert next_cmaes_run("ipop", {"large": 1}, 3000, 12, 0.3, 4096, FixedU(0.5)) == CmaesRun("large", 4096, 0.3)


def test_bipop_runs_the_regime_that_spent_less_with_hansens_population_and_step():
    # the small regime has spent less: U = 0.5 gives population floor(12 (96 / 24)^0.25) = 16 and
    # step 0.3 x 10^-1 (Hansen 2009, eq. for lambda_s and sigma_s)
    got = next_cmaes_run("bipop", {"large": 500, "small": 100}, 96, 12, 0.3, 4096, FixedU(0.5))
    assert got.regime == "small" and got.popsize == math.floor(12 * 4.0**0.25) == 16
    assert got.sigma0 == pytest.approx(0.03, rel=1e-12)
    # U = 0: the default population at the full step; U -> 1: half the last large population, 1 % step
    assert next_cmaes_run("bipop", {"large": 5, "small": 0}, 96, 12, 0.3, 4096, FixedU(0.0)) == CmaesRun(
        "small", 12, 0.3
    )
    top = next_cmaes_run("bipop", {"large": 5, "small": 0}, 96, 12, 0.3, 4096, FixedU(0.999999))
    assert top.popsize == 47 and top.sigma0 == pytest.approx(0.003, rel=1e-4)
    # the large regime has spent no more: it runs, doubled
    assert next_cmaes_run("bipop", {"large": 100, "small": 100}, 96, 12, 0.3, 4096, FixedU(0.5)) == CmaesRun(
        "large", 192, 0.3
    )


def _runs(restarts: str, dim: int, budget: int, monkeypatch) -> list[tuple[int, float, int]]:
    """(population, initial step, evaluations) of every CMA-ES run on a flat objective (each run
    stops at once on cma's flat-fitness rule) until ``budget`` evaluations are spent."""
    import cma

    runs: list = []
    real = cma.CMAEvolutionStrategy

    def spy(x0, sigma, opts):
        es = real(x0, sigma, opts)
        runs.append((es, sigma))
        return es

    monkeypatch.setattr(cma, "CMAEvolutionStrategy", spy)
    n = [0]

    def f(x):
        if n[0] + len(x) > budget:
            raise BudgetSpent
        n[0] += len(x)
        return np.zeros(len(x))

    with pytest.raises(BudgetSpent):
        make_optimizer(CmaesConfig(name="cmaes", restarts=restarts, sigma0=0.3), dim, 0).run(f)
    return [(es.popsize, sigma, es.countevals) for es, sigma in runs]


def test_a_bipop_search_balances_its_regimes_and_ipop_only_doubles(monkeypatch):
    default = 4 + int(3 * math.log(5))
    ipop = _runs("ipop", 5, 3000, monkeypatch)
    assert [p for p, _, _ in ipop] == [default * 2**i for i in range(len(ipop))]
    assert all(s == 0.3 for _, s, _ in ipop)

    bipop = _runs("bipop", 5, 3000, monkeypatch)
    spent = {"large": 0, "small": 0}
    large = default
    for i, (pop, sigma, evals) in enumerate(bipop):
        regime = "small" if i and spent["small"] < spent["large"] else "large"
        if regime == "large":
            assert (pop, sigma) == (default if i == 0 else 2 * large, 0.3)
            large = pop
        else:  # between the default and half the last large population; a step of 1-100 % of sigma0
            assert default <= pop <= max(default, large // 2) and 0.003 - 1e-12 <= sigma <= 0.3
        spent[regime] += evals
    assert spent["small"] > 0 and len({p for p, _, _ in bipop}) > 2
    # the budget each regime has spent differs by at most the last run's evaluations
    assert abs(spent["large"] - spent["small"]) <= max(e for _, _, e in bipop[-2:])


def _designs(search, budget: int) -> list[np.ndarray]:
    """Every batch of designs ``search(f)`` asks for on a multimodal objective of ``budget`` evaluations."""
    asked: list[np.ndarray] = []

    def f(x):
        if sum(len(a) for a in asked) >= budget:
            raise BudgetSpent
        asked.append(np.array(x))
        return np.sum((x - 0.3) ** 2 + 0.5 * (1 - np.cos(12 * (x - 0.3))), axis=1)

    with pytest.raises(BudgetSpent):
        search(f)
    return asked


def _fmin2_ipop(dim: int, seed: int):
    """cma's own IPOP restarts (``cma.fmin2``) set up as close to ours as its options allow."""
    import cma

    rng, runs = np.random.default_rng(seed), [0]

    def x0():  # the first run at the box's centre, the restarts at random points of our generator
        runs[0] += 1
        return np.full(dim, 0.5) if runs[0] == 1 else rng.random(dim)

    opts = {
        "bounds": [0.0, 1.0],
        "seed": seed * 1000 + 1,
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
        "popsize": 4 + int(3 * math.log(dim)),
        "eval_final_mean": False,
    }
    return lambda f: cma.fmin2(None, x0, 0.3, opts, parallel_objective=lambda x: list(f(np.asarray(x))), restarts=10**9)


def test_cmas_own_ipop_asks_for_our_designs_until_the_population_cap_binds():
    """Why CMAES.run keeps its own restart loop (see the comment there): cma.fmin2's IPOP asks for the
    same designs as ours while the population is below ``max_popsize``, but has no cap."""
    dim, seed = 3, 1
    ours = _designs(make_optimizer(CmaesConfig(name="cmaes", sigma0=0.3), dim, seed).run, 5000)
    theirs = _designs(_fmin2_ipop(dim, seed), 5000)
    assert max(len(a) for a in ours) < 4096 and len(ours) == len(theirs)
    assert all(np.array_equal(a, b) for a, b in zip(ours, theirs))
    capped = _designs(make_optimizer(CmaesConfig(name="cmaes", sigma0=0.3, max_popsize=14), dim, seed).run, 5000)
    assert max(len(a) for a in capped) == 14 and max(len(a) for a in theirs) > 14
