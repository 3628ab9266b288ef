"""The comparison's arithmetic on hand-made job results, and compare driven with plugins.

:func:`uavrl.compare.statistics.summarise` and :func:`beats_truth` read ``result.json`` files
(:class:`~uavrl.reporting.records.SolverResult`); here they are written by hand so every number has an independent expected value: the gap to the ground truth
(relative to the ground truth for energies, a difference for outages and for a plugin problem in %),
its sign, the target a best-so-far must reach, what beats the ground truth, the 95 % t-interval.
Then the real ``uavrl.compare`` runs a plugin case (the test-local family ``wobble`` and problem
``Pcov`` in %) with the plugin SAC agent, at tiny budgets. Also the strict-JSON check, the resume's
refusal of physics overrides, Pareto dominance and NSGA-II's evaluation count, each of which a
one-token slip would break.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import entry_process
from scipy.stats import t as student_t

from uavrl.compare.report import headline_cell
from uavrl.compare.statistics import beats_truth, summarise
from uavrl.configuration.experiment import SearchSpace
from uavrl.problems import PROBLEMS
from uavrl.reporting.records import SolverResult

PLUGINS = Path(__file__).resolve().parent / "plugins"


def _result(
    kind: str,
    objective: float,
    *,
    search: float | None = None,
    feasible: bool = True,
    seed: int = 0,
    trace: list[list] | None = None,
    tmax: float = 30.0,
) -> SolverResult:
    """A ``result.json`` as every solver writes it (the fields compare reads), read back."""
    unit = PROBLEMS[kind].unit
    return SolverResult.from_json(
        {
            "problem": {"name": kind, "kind": kind, "objective_unit": unit},
            "objective_unit": unit,
            "feasible": feasible,
            "seed": seed,
            "design": {"k": 0.5 + seed, "zeta": 12.0},
            "best": {
                "objective": objective,
                "search_objective": objective if search is None else search,
                "tmax_worst_s": tmax,
                "avg_power_w": 500.0,
                "feasible": feasible,
            },
            "evaluations": 100,
            "wall_time_s": 2.0 + seed,
            "trace": trace or [[1, 0.1, objective, feasible, None]],
            "least_tmax": None,
        }
    )


# ---- the gap, its sign, the target, the interval ------------------------------------------------
def test_energy_gap_is_relative_to_the_ground_truth_and_positive_when_worse():
    truth = _result("min_power", 200.0, search=190.0)
    runs = [_result("min_power", obj, seed=i) for i, obj in enumerate((220.0, 204.0, 202.0))]
    got = summarise(truth, runs, within=0.01)
    gaps = [s["gap"] for s in got["seeds"]]
    assert gaps == pytest.approx([100 * (o - 200.0) / 200.0 for o in (220.0, 204.0, 202.0)], rel=1e-12)
    assert gaps == pytest.approx([10.0, 2.0, 1.0], rel=1e-12)  # not 100 (o - 200) / o: 9.09, 1.96, 0.99
    n = 3
    mean = statistics.fmean(gaps)
    half = student_t.ppf(0.975, n - 1) * statistics.stdev(gaps) / math.sqrt(n)
    assert got["gap_mean"] == pytest.approx(mean, rel=1e-12)
    assert got["gap_ci95"] == pytest.approx(half, rel=1e-12)
    assert got["objective_mean"] == pytest.approx(statistics.fmean([220.0, 204.0, 202.0]), rel=1e-12)
    assert got["objective_ci95"] == pytest.approx(
        student_t.ppf(0.975, 2) * statistics.stdev([220.0, 204.0, 202.0]) / math.sqrt(3), rel=1e-12
    )
    assert summarise(truth, runs[:1], within=0.01)["gap_ci95"] == 0.0  # one seed: no interval


def test_a_better_design_has_a_negative_gap_and_beats_the_ground_truth():
    truth = _result("min_power", 200.0)
    runs = [
        _result("min_power", 190.0, seed=0),
        _result("min_power", 210.0, seed=1),
        _result("min_power", 200.0 * (1 - 1e-12), seed=2),  # the same design to rounding: no win
        _result("min_power", 150.0, seed=3, feasible=False),
    ]  # infeasible: beats nothing
    got = summarise(truth, runs, within=0.01)
    assert [s["gap"] for s in got["seeds"]][:2] == pytest.approx([-5.0, 5.0], rel=1e-12)
    report = {
        "cases": {
            "P1": {
                "truth": {
                    "objective": 200.0,
                    "feasible": True,
                    "unit": "W",
                    "tmax_worst_s": 30.0,
                    "problem": truth.problem,
                },
                "solvers": {"cmaes": got},
            }
        }
    }
    beaten = beats_truth(report)
    assert [(b["seed"], b["by"]) for b in beaten] == [(0, pytest.approx(-10.0))]
    assert headline_cell(report["cases"]["P1"], got) == f"{got['gap_mean']:+.2f} % (3/4 feasible)"


def test_target_reached_at_the_first_trace_point_within_the_fraction():
    # search objective 100: with within=0.5 the target is exactly 150 (reached at <=, not only <)
    truth = _result("min_power", 101.0, search=100.0)
    trace = [[10, 1.0, 170.0, True, None], [20, 2.0, 150.0, True, None], [30, 3.0, 120.0, True, None]]
    late = [[10, 1.0, 150.0 + 1e-6, True, None], [40, 4.0, 149.0, True, None]]
    never = [[10, 1.0, 100.0, False, None], [50, 5.0, 151.0, True, None]]  # infeasible points do not count
    runs = [
        _result("min_power", 110.0, seed=0, trace=trace),
        _result("min_power", 110.0, seed=1, trace=late),
        _result("min_power", 110.0, seed=2, trace=never),
    ]
    got = summarise(truth, runs, within=0.5)
    assert [s["evals_to_target"] for s in got["seeds"]] == [20.0, 40.0, None]
    assert [s["seconds_to_target"] for s in got["seeds"]] == [2.0, 4.0, None]
    assert got["reached"] == 2 and got["evals_to_target_median"] == 40.0
    assert PROBLEMS["min_power"].target(100.0, 0.5) == 150.0


def test_outage_gap_is_a_difference_in_seconds():
    truth = _result("min_outage", 34.0, search=33.0)
    trace = [[5, 0.5, 33.0 + 1e-10, True, None]]  # the ground truth's search objective, to rounding
    runs = [_result("min_outage", 36.5, seed=0, trace=trace), _result("min_outage", 33.5, seed=1)]
    got = summarise(truth, runs, within=0.01)
    assert [s["gap"] for s in got["seeds"]] == pytest.approx([2.5, -0.5], abs=1e-12)
    assert got["seeds"][0]["evals_to_target"] == 5.0 and got["seeds"][1]["evals_to_target"] is None
    case = {
        "truth": {"objective": 34.0, "feasible": True, "unit": "s", "tmax_worst_s": 34.0, "problem": truth.problem},
        "solvers": {"de": got},
    }
    assert headline_cell(case, got) == f"{got['gap_mean']:+.3g} s"
    assert [b["seed"] for b in beats_truth({"cases": {"P3a": case}})] == [1]


@pytest.fixture
def mean_outage() -> None:
    """The test-local plugin problem ``min_mean_outage`` (in %) registered in this process."""
    sys.path.insert(0, str(PLUGINS))
    try:
        import mean_outage  # noqa: F401 (registers min_mean_outage)
    finally:
        sys.path.remove(str(PLUGINS))


def test_a_plugin_problem_in_percent_is_reported_in_its_own_unit(mean_outage):
    cls = PROBLEMS["min_mean_outage"]
    assert cls.unit == "%" and cls.gap_unit() == "%" and not cls.relative_gap
    truth = _result("min_mean_outage", 12.0)
    got = summarise(truth, [_result("min_mean_outage", 13.5), _result("min_mean_outage", 11.0, seed=1)], within=0.01)
    assert [s["gap"] for s in got["seeds"]] == pytest.approx([1.5, -1.0], abs=1e-12)  # percentage points
    case = {
        "truth": {"objective": 12.0, "feasible": True, "unit": "%", "tmax_worst_s": 30.0, "problem": truth.problem},
        "solvers": {"sac": got},
    }
    assert headline_cell(case, got) == "+0.25 %"
    assert "s" not in headline_cell(case, got)


# ---- one-token slips elsewhere the comparison relies on ------------------------------------------
def test_strict_json_refuses_nan_and_infinity_anywhere():
    from uavrl.shell.runs import strict_json

    for bad in ({"a": [1.0, math.nan]}, {"a": {"b": math.inf}}, [-math.inf]):
        with pytest.raises(ValueError, match="non-finite"):
            strict_json(bad)
    assert json.loads(strict_json({"a": [1.0, 2.5e300]})) == {"a": [1.0, 2.5e300]}


@pytest.mark.parametrize("module", ["evaluate", "frontier", "compare.job"])  # compare: every solver's keys
def test_a_resume_refuses_energy_overrides(tmp_path, module):
    import importlib

    from omegaconf import OmegaConf

    from uavrl.shell.app import resumed_config
    from uavrl.configuration.config import compose
    from uavrl.core.errors import ConfigError
    from uavrl.shell.runs import RunFolder

    mod = importlib.import_module(f"uavrl.{module}")
    entry = mod.ENTRY
    cfg = compose(entry.name, [])
    folder = RunFolder.create(
        tmp_path / "run",
        key="hydra.run.dir",
        config_yaml=OmegaConf.to_yaml(cfg, resolve=True),
        info={"entry": entry.name, "overrides": []},
        unique=False,
    )
    for override in ("energy.dt=0.5", "energy.method=leg" if module != "frontier" else "energy.dt=2.0"):
        with pytest.raises(ConfigError, match=f"resume: {override} cannot change on resume"):
            resumed_config(entry, folder, [override])
    assert resumed_config(entry, folder, ["limits.hours=2.5"]).limits.hours == 2.5  # what a resume may change


def test_pareto_dominance():
    from uavrl.solvers.front import pareto_indices

    tmax = np.array([10.0, 20.0, 10.0, 30.0, 5.0, np.nan, 20.0])
    power = np.array([100.0, 90.0, 120.0, 95.0, 200.0, 1.0, 90.0])
    # 2 is dominated by 0 (same T_max, more power), 3 by 1 (longer and more power), 6 equals 1 (the
    # first is kept); a NaN is never on the front; sorted by T_max
    assert pareto_indices(tmax, power).tolist() == [4, 0, 1]


def test_nsga2_spends_evaluations_not_generations():
    from uavrl.solvers.front import ParetoSettings, nsga2_front
    from uavrl.physics import Scenario
    from uavrl.physics.curves import make_curve

    curve = make_curve("spiral", Scenario())
    box = torch.tensor([[0.5, 11.0, 1000.0], [0.9, 15.0, 1000.0]], dtype=torch.float64)
    space = SearchSpace(curve, curve.default_design(), box, (0, 1))
    calls = []

    def evaluate(params: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:  # a cheap stand-in trade-off
        calls.append(len(params))
        x = params.numpy()
        return x[:, 0], 1.0 / x[:, 0] + x[:, 1]

    s = ParetoSettings(method="nsga2", pop_size=8, evaluations=24)
    points = nsga2_front(space, s, evaluate, seed=0)
    assert sum(calls) == len(points.params) == 24  # 3 generations of 8, not 24 generations


# ---- compare driven with the test-local plugins --------------------------------------------------
@pytest.mark.slow  # about a minute on 2 busy cores
def test_compare_runs_a_plugin_case_with_the_plugin_sac_agent(tmp_path, mean_outage):
    out = tmp_path / "cmp"
    env = {
        **os.environ,
        "WANDB_MODE": "disabled",
        "UAVRL_PLUGINS": "wobble,mean_outage,sac_agent",
        "PYTHONPATH": os.pathsep.join([str(PLUGINS), *filter(None, [os.environ.get("PYTHONPATH")])]),
    }
    args = [
        f"hydra.searchpath=[file://{PLUGINS / 'conf'}]",
        "compare=quick",
        f"compare.dir={out}",
        "compare.cases=[Pcov_wobble]",
        "compare.solvers=[sac,random]",
        "compare.seeds=1",
        "compare.budget=64",
        "scan.n=4",
        "scan.refine=none",
        "scan.validate=2",
        "scan.refine_top=2",
        "scan.polish_top=0",
        "env.grid_n=11",
        "env.dt=10",
        "coverage.grid_n=11",
        "coverage.dt=10",
        "agent.batch_size=16",
        "train.init_random_frames=32",
    ]
    p = entry_process("compare", *args, cwd=tmp_path, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    report = json.loads((out / "compare.json").read_text())
    case = report["cases"]["Pcov_wobble"]
    truth = case["truth"]
    assert truth["unit"] == "%" and truth["problem"]["kind"] == "min_mean_outage" and truth["curve"] == "wobble"
    assert set(case["solvers"]) == {"sac", "random"} and report["missing"] == []
    for solver, v in case["solvers"].items():
        (seed,) = v["seeds"]
        result = json.loads((out / "jobs" / "Pcov_wobble" / solver / "s0" / "result.json").read_text())
        assert seed["objective"] == result["best"]["objective"]
        assert seed["gap"] == pytest.approx(result["best"]["objective"] - truth["objective"], abs=1e-12)
        assert headline_cell(case, v).endswith(" %")  # percentage points of the problem's own unit, not seconds
    assert json.loads((out / "jobs" / "Pcov_wobble" / "sac" / "s0" / "result.json").read_text())["solver"] == "sac"


# ---- a best-known ground truth (case.truth=best_known: no grid at D > 3) -----------------------------------
def test_best_known_is_the_best_validated_run_and_every_gap_is_measured_from_it():
    from uavrl.compare.report import markdown
    from uavrl.compare.settings import BEST_KNOWN
    from uavrl.compare.truth import best_known

    runs = {
        "cmaes": [_result("min_outage", 26.0, seed=0), _result("min_outage", 23.5, seed=1)],
        "random": [
            _result("min_outage", 20.0, seed=0, feasible=False),  # infeasible: never the truth
            _result("min_outage", 23.5, seed=1),
        ],
    }  # a tie: the first in order stays
    truth = best_known(runs)
    assert truth.best.objective == 23.5 and truth.extra["known_from"] == "cmaes seed 1"
    assert truth.extra["truth_kind"] == BEST_KNOWN
    got = {s: summarise(truth, rs, within=0.01) for s, rs in runs.items()}
    assert [r["gap"] for r in got["cmaes"]["seeds"]] == pytest.approx([2.5, 0.0], abs=1e-12)  # seconds, >= 0
    assert got["cmaes"]["gap_mean"] == pytest.approx(1.25, rel=1e-12)
    assert got["random"]["seeds"][1]["gap"] == 0.0
    t = {
        "objective": 23.5,
        "feasible": True,
        "unit": "s",
        "tmax_worst_s": 30.0,
        "problem": truth.problem,
        "design": {"k": 1.5},
        "curve": "spiral",
        "kind": BEST_KNOWN,
        "known_from": "cmaes seed 1",
        "avg_power_w": 500.0,
        "evaluations": 100,
        "wall_time_s": 1.0,
        "bounds": {
            "gap_to_floor_w": 400.16,
            "gap_to_floor_pct": 400.8,
            "level_flight_min_power_w": 99.84,
            "covering": "5 disks can cover the cell",
        },
    }
    report = {
        "settings": {"name": "x", "budget": 10, "seeds": 2, "within": 0.01, "solvers": ["cmaes", "random"]},
        "cases": {"P3a_schedule": {"truth": t, "solvers": got}},
        "missing": [],
    }
    assert beats_truth(report) == []  # the best of these very runs: nothing beats it
    md, headline = markdown({**report, "beats_truth": []})
    assert "| P3a_schedule | 23.5 s (best known) | +1.25 s | +0 s (1/2 feasible) |" in headline
    assert "Best known (no grid at this dimension" in md and "cmaes seed 1" in md
    assert "400.2 W (401 %) above the level-flight floor 99.84 W; 5 disks can cover the cell" in md
    # all infeasible: the least worst T_max
    worst = best_known(
        {
            "de": [
                _result("min_power_outage_cap", 300.0, feasible=False, tmax=80.0),
                _result("min_power_outage_cap", 900.0, seed=1, feasible=False, tmax=61.0),
            ]
        }
    )
    assert worst.best.tmax_worst_s == 61.0 and worst.extra["known_from"] == "de seed 1"
    assert best_known({"de": []}) is None


def test_a_best_known_case_has_no_ground_truth_job(monkeypatch):
    from uavrl.compare import __main__ as compare
    from uavrl.compare.truth import truth_kind

    kinds = {"P1": "scan", "P3a_schedule": "best_known"}
    monkeypatch.setattr(compare, "truth_kind", lambda case, argv: kinds[case])  # where the phases read it
    c = compare.CompareSettings(cases=("P1", "P3a_schedule"), solvers=("cmaes",), seeds=2)
    truth, jobs = compare.comparison_phases(c, [])
    assert "case=P1" in truth.overrides and "solver=scan" in truth.overrides
    assert "case=P1,P3a_schedule" in jobs.overrides
    only = compare.comparison_phases(compare.CompareSettings(cases=("P3a_schedule",), solvers=("cmaes",)), [])
    assert [p.name for p in only] == ["jobs"]
    monkeypatch.undo()
    assert truth_kind("P3a_schedule", []) == "best_known" and truth_kind("P3a", []) == "scan"


# ---- spreads that suit few seeds ----------------------------------------------------------------
def test_few_seeds_give_min_median_max_and_many_an_iqm_with_a_bootstrap_interval():
    """< 5 seeds: min / median / max (a 95 % t-interval of 2 seeds spans thousands of seconds for a
    value in [0, 1000]); >= 5: the interquartile mean (the middle half of the sorted values) with a
    percentile-bootstrap interval inside the values' range."""
    from uavrl.compare.statistics import FEW_SEEDS, spread, spread_text

    assert spread([30.0, 48.0, 35.0]) == {"min": 30.0, "median": 35.0, "max": 48.0}
    assert spread_text(spread([30.0, 48.0, 35.0])) == "30 / 35 / 48"
    assert spread_text(spread([7.0, 7.0])) == "7"
    values = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 100.0]
    assert FEW_SEEDS <= len(values)
    s = spread(values)
    assert s["iqm"] == pytest.approx(statistics.fmean([3.0, 4.0, 5.0, 6.0]), rel=1e-12)  # not the mean, 16
    assert values[0] <= s["iqm_lo"] < s["iqm"] < s["iqm_hi"] <= values[-1]
    assert s == spread(values)  # a fixed generator: the same report twice
    assert spread_text(s).startswith("IQM 4.5 [")


def test_an_infeasible_case_headline_shows_the_seeds_spread_of_least_tmax():
    truth = _result("min_power_outage_cap", 500.0, feasible=False, tmax=34.0)
    runs = [_result("min_power_outage_cap", 500.0, seed=i, feasible=False, tmax=t) for i, t in enumerate((44.5, 34.0))]
    got = summarise(truth, runs, within=0.01)
    case = {"truth": {"feasible": False, "problem": truth.problem}}
    assert headline_cell(case, got) == "least T_max 34 / 39.25 / 44.5 s (0/2 feasible)"


@pytest.mark.parametrize("solver,kind", [("td3_nolearn", "agent"), ("cmaes_bipop", "optimizer")])
def test_a_compared_job_reports_the_solver_by_its_compared_name(solver, kind):
    """result.json's ``solver`` (and the job's summary line) is the name compared, not the agent's or
    optimiser's (``td3_nolearn`` is TD3 without gradient steps, not "td3")."""
    from uavrl.compare.job import job_prepare
    from uavrl.configuration.config import compose

    got, plan = job_prepare(compose("compare", ["case=P1", f"solver={solver}", "compare=quick"]))
    assert got == kind and plan.name == solver


def test_the_convergence_median_never_rises_when_a_seed_starts_later(monkeypatch, tmp_path):
    """Two seeds of one solver, the second's first design (at 3 s, 40 % above the truth) arriving after
    the first seed reached 0.5 %: the median over seeds is drawn from where both have a design, so it
    is non-increasing (drawn from the first seed's start it would jump from 0.5 % to 20 %)."""
    from uavrl.compare import report as compare
    from uavrl.reporting import plots

    figs = []
    monkeypatch.setattr(plots, "save_figure", lambda fig, path: figs.append(fig))
    truth = _result("min_power", 100.0).with_extra(truth_kind="scan")
    # trace points: evaluations, wall time (s), objective (W), feasible, worst T_max (s)
    early = _result("min_power", 100.5, trace=[[1, 0.1, 110.0, True, 5.0], [5, 0.5, 100.5, True, 5.0]])
    late = _result("min_power", 100.2, trace=[[30, 3.0, 140.0, True, 5.0], [40, 4.0, 100.2, True, 5.0]])
    compare.plot_convergence(tmp_path / "c.png", "P1", truth, {"cmaes": [early, late]})
    (fig,) = figs
    for ax in fig.axes:
        (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "cmaes"]
        y = np.asarray(line.get_ydata(), dtype=float)
        y = y[np.isfinite(y)]
        assert y.size and np.all(np.diff(y) <= 0)
        assert y[0] == pytest.approx(
            max(compare_gap(140.0), compare_gap(100.5)) / 2 + min(compare_gap(140.0), compare_gap(100.5)) / 2, rel=1e-12
        )  # the median of the two seeds at the later start
    plots.plt.close(fig)


def compare_gap(objective_w: float, truth_w: float = 100.0) -> float:
    """The relative gap in % the convergence figure draws for P1."""
    return 100.0 * (objective_w - truth_w) / truth_w
