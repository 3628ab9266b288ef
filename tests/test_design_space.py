"""The design space: the flight period tau as a design parameter, the coverage horizon apart from
it, and ``curve.search`` (which parameters a solver moves).

Reference values ("main" below) were computed with the code before tau became a design
parameter (commit ec05007, ``evaluate_designs`` at grid_n 21, coverage.dt 1 s, energy.dt 1 s; its
window ``tau`` is today's ``horizon`` of 1000 s) and are kept here as literals.
"""

from __future__ import annotations

import json
import math
import re

import pytest
import torch

from uavrl.configuration.config import compose
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import build_physics
from uavrl.physics import (
    CoverageSpec,
    EnergySpec,
    Scenario,
    evaluate_designs,
    make_curve,
    oval_power_eq16,
    spiral_power_eq13,
)

F64 = torch.float64
TINY = ["env.grid_n=11", "env.dt=5", "coverage.grid_n=11", "coverage.dt=5", "figures=false"]


# ---- the period of a design -------------------------------------------------------------------
@pytest.mark.parametrize("tau", [400.0, 401.5, 2500.0])
def test_spiral_energy_at_its_own_period_is_eq13_at_that_period(tau):
    """The ``leg`` method is the mean of eq. (13) at t = j h, j = 1..n, n = ceil(tau/dt), h = tau/n,
    with the design's own tau in eq. (13); ``cycle`` drops the m A.V term. Eq. (13) and eq. (8)
    from exact derivatives are the same function written two ways: rounding only (1e-9)."""
    s = Scenario()
    sp = make_curve("spiral", s, wrap="period4")
    k, zeta, dt = 0.77, 13.4163, 1.0
    n = math.ceil(tau / dt)
    t = torch.arange(1, n + 1, dtype=F64) * (tau / n)
    for method, kinetic in (("leg", True), ("cycle", False)):
        want = spiral_power_eq13(t, torch.tensor(k, dtype=F64), torch.tensor(zeta, dtype=F64), tau, s, kinetic).mean()
        got = sp.average_power(torch.tensor([[k, zeta, tau]], dtype=F64), method, dt)
        assert float(got[0]) == pytest.approx(float(want), rel=1e-9), (method, tau)
    # the period matters: the same shape flown in another time costs another power
    other = sp.average_power(torch.tensor([[k, zeta, 1000.0]], dtype=F64), "cycle", dt)
    assert abs(float(other[0]) - float(got[0])) > 1.0


def ring_power(q: float, tau: float, s: Scenario) -> float:
    """Eq. (16) written out: P(q) = tau/(2 pi q) (c2 + 16 pi^4 q^2 (c2 + c1 g^2 q^2) / (g^2 tau^4))."""
    return tau / (2 * math.pi * q) * (s.c2 + 16 * math.pi**4 * q**2 * (s.c2 + s.c1 * s.g**2 * q**2) / (s.g**2 * tau**4))


@pytest.mark.parametrize("tau", [300.0, 1000.0, 3001.0])
def test_oval_energy_at_its_own_period_is_eq16_at_that_period(tau):
    """A ring a = b = q flown once per tau has constant speed 2 pi q / tau: ``exact`` equals eq. (16)
    at that tau. ``eq16`` is eq. (16) at the midpoints q_j of n = ceil(tau/4/dt) steps over a quarter."""
    s = Scenario()
    ov = make_curve("oval", s)
    q = 2500.0
    ring = ov.average_power(torch.tensor([[q, q, tau]], dtype=F64), "exact", 1.0)
    assert float(ring[0]) == pytest.approx(ring_power(q, tau, s), rel=1e-12)
    assert float(oval_power_eq16(torch.tensor(q, dtype=F64), tau, s)) == pytest.approx(ring_power(q, tau, s), rel=1e-14)
    a, b, dt = 1000.0, 3500.0, 1.0
    n = math.ceil(tau / 4 / dt)
    want = sum(ring_power(a + (b - a) * (j + 0.5) / n, tau, s) for j in range(n)) / n
    got = ov.average_power(torch.tensor([[a, b, tau]], dtype=F64), "eq16", dt)
    assert float(got[0]) == pytest.approx(want, rel=1e-12)


def test_offsets_and_period_scale_with_each_designs_tau():
    """T_i = i tau/(N+1) (spiral), i tau/N (oval) with each row's tau; periods 4 tau and tau."""
    s = Scenario(N=3)
    sp, ov = make_curve("spiral", s), make_curve("oval", s)
    params = torch.tensor([[0.77, 13.4, 400.0], [0.77, 13.4, 1000.0]], dtype=F64)
    i = torch.arange(1, 4, dtype=F64)
    assert torch.allclose(sp.offsets(params)[0], torch.stack((i * 400 / 4, i * 1000 / 4)), rtol=1e-15, atol=0)
    assert torch.equal(sp.period(params), torch.tensor([1600.0, 4000.0], dtype=F64))
    ovp = torch.tensor([[1000.0, 3000.0, 250.0], [1000.0, 3000.0, 1000.0]], dtype=F64)
    assert torch.allclose(ov.offsets(ovp)[0], torch.stack((i * 250 / 3, i * 1000 / 3)), rtol=1e-15, atol=0)
    assert torch.equal(ov.period(ovp), torch.tensor([250.0, 1000.0], dtype=F64))
    # a UAV is back where it was after its own period, and not after a third of it
    t = torch.linspace(3.0, 997.0, 40, dtype=F64)
    xy = ov.positions(ovp[:1], t)
    assert torch.allclose(ov.positions(ovp[:1], t + 250.0), xy, atol=1e-6)
    assert not torch.allclose(ov.positions(ovp[:1], t + 250.0 / 3), xy, atol=1.0)


def test_a_mixed_batch_evaluates_each_design_as_alone():
    """Per-design tau in one batch: every design's power and maps are exactly its own (both windows)."""
    s = Scenario()
    for name, rows in (
        ("spiral", [[0.77, 13.4163, 400.0], [0.5, 30.0, 1000.0], [0.9, 5.0, 401.5]]),
        ("oval", [[2510.0, 4000.0, 250.0], [800.0, 2500.0, 1000.0], [0.0, 1500.0, 733.0]]),
    ):
        curve = make_curve(name, s)
        params = torch.tensor(rows, dtype=F64)
        for window in ("horizon", "steady"):
            spec = CoverageSpec(grid_n=15, dt=2.0, window=window)
            ev = evaluate_designs(curve, params, EnergySpec(dt=1.0), spec)
            for j in range(len(rows)):
                one = evaluate_designs(curve, params[j : j + 1], EnergySpec(dt=1.0), spec)
                assert torch.equal(ev.avg_power_w[j : j + 1], one.avg_power_w), (name, window, j)
                assert torch.equal(ev.cov.pc[j : j + 1], one.cov.pc) and torch.equal(
                    ev.cov.tmax[j : j + 1], one.cov.tmax
                )


# ---- the horizon ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name,design,repeats",
    [
        ("oval", [800.0, 2500.0, 250.0], 4),  # period tau = 250 s, horizon 1000 s
        ("spiral", [0.6, 20.0, 100.0], 3),  # period 4 tau = 400 s, horizon 1200 s
    ],
)
def test_maps_over_a_multiple_of_the_period_equal_the_periodic_pattern(name, design, repeats):
    """Over a horizon of whole periods, P_c is that of one period, and T_max the longest cyclic
    outage of one period (the steady window), except at points never covered (T_max = horizon)."""
    s = Scenario(N=3)
    curve = make_curve(name, s, **({"schedule": "both"} if name == "oval" else {}))
    params = torch.tensor([design], dtype=F64)
    period = float(curve.period(params)[0])
    steady = evaluate_designs(curve, params, spec=CoverageSpec(grid_n=21, dt=1.0, window="steady")).cov
    horizon = repeats * period
    long = evaluate_designs(curve, params, spec=CoverageSpec(grid_n=21, dt=1.0, window="horizon", horizon=horizon)).cov
    assert torch.equal(long.pc, steady.pc)
    seen = steady.pc > 0
    assert bool(seen.any())
    assert torch.equal(long.tmax[seen], steady.tmax[seen])
    assert bool((long.tmax[~seen] == horizon).all())
    assert float(steady.tmax[seen].max()) > 0  # the pattern has outages to compare
    # the horizon, not the period, is the span a design is judged over
    short = evaluate_designs(
        curve, params, spec=CoverageSpec(grid_n=21, dt=1.0, window="horizon", horizon=period / 2)
    ).cov
    assert not torch.equal(short.pc, steady.pc) or not torch.equal(short.tmax, steady.tmax)


# ---- the defaults reproduce main ---------------------------------------------------------------------
MAIN = [  # curve, options, N, design, energy.method, window, avg power W, worst T_max s, sum P_c, sum T_max s
    ("spiral", {}, 5, [0.77, 13.4163], "default", "horizon", 102.15136126200183, 201.0, 295.90999999999997, 11797.0),
    ("spiral", {}, 5, [0.5, 30.0], "default", "steady", 673.5973831306922, 149.0, 259.68649999999997, 36829.0),
    ("spiral", {"wrap": "sawtooth"}, 5, [0.9, 5.0], "leg", "horizon", 167.18393936159796, 463.0, 237.55, 65002.0),
    (
        "oval",
        {"schedule": "both", "traverse": "jump"},
        5,
        [500.0, 3500.0],
        "eq16",
        "steady",
        235.13726809242752,
        484.0,
        248.30599999999998,
        53020.0,
    ),
    (
        "oval",
        {"schedule": "both"},
        5,
        [800.0, 2500.0],
        "exact",
        "horizon",
        189.47748912176712,
        715.0,
        197.314,
        100868.0,
    ),
    (
        "oval",
        {"schedule": "rotate"},
        3,
        [0.0, 1500.0],
        "exact",
        "steady",
        294.9904424048973,
        845.0,
        264.14799999999997,
        30068.0,
    ),
]


@pytest.mark.parametrize("case", MAIN, ids=[f"{c[0]}-{c[5]}-{i}" for i, c in enumerate(MAIN)])
def test_defaults_reproduce_the_results_of_main(case):
    """A design without tau is at Table 1's tau = 1000 s, measured over the 1000 s horizon: the
    numbers of main, the power bit for bit."""
    name, opts, n, design, method, window, power, tmax, pc_sum, tmax_sum = case
    curve = make_curve(name, Scenario(N=n), **opts)
    for params in (torch.tensor([design], dtype=F64), torch.tensor([[*design, 1000.0]], dtype=F64)):
        ev = evaluate_designs(
            curve, params, EnergySpec(method=method, dt=1.0), CoverageSpec(grid_n=21, dt=1.0, window=window)
        )
        assert float(ev.avg_power_w[0]) == power
        assert float(ev.cov.tmax_worst[0]) == tmax
        assert float(ev.cov.pc.sum()) == pytest.approx(pc_sum, rel=1e-13)
        assert float(ev.cov.tmax.sum()) == tmax_sum


def test_config_defaults_are_table_1_and_one_source():
    """curve.tau = 1000 s and coverage.horizon = 1000 s by default; tau is no scenario key."""
    phys = build_physics(compose("evaluate", ["curve=oval"]))
    assert phys.design.tolist() == [[2510.0, 4000.0, 1000.0]]
    assert phys.coverage.window == "horizon" and phys.coverage.horizon == 1000.0
    assert phys.space.names == ("a", "b")
    assert phys.box[:, phys.curve.param_names.index("tau")].tolist() == [100.0, 4000.0]
    with pytest.raises(ConfigError, match="scenario.tau"):
        compose("evaluate", ["scenario.tau=400"])


# ---- curve.search --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "search,words",
    [
        ("[a,c]", "unknown parameter 'c'"),
        ("[a,a]", "'a' is listed twice"),
        ("[]", "allowed a non-empty list of a, b, tau"),
    ],
)
def test_search_refuses_unknown_duplicate_or_empty(search, words):
    with pytest.raises(ConfigError, match=words):
        build_physics(compose("optimize", ["curve=oval", f"curve.search={search}"]))


def test_search_refusal_is_one_line_and_exit_2(tmp_path, capsys):
    """``python -m uavrl.optimize curve.search=[k,zeta,zeta]`` (its main, in this process)."""
    from uavrl.optimize import main

    assert main(["curve=spiral", "curve.search=[k,zeta,zeta]", f"hydra.run.dir={tmp_path / 'run'}"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "curve.search=[k,zeta,zeta]" in lines[0] and "'zeta' is listed twice" in lines[0]
    assert not (tmp_path / "run").exists()


def _optimize(tmp_path, monkeypatch, overrides: list[str]) -> tuple[dict, torch.Tensor]:
    """Run uavrl.optimize in this process; returns result.json and every design it evaluated."""
    import uavrl.solvers.objective as objective
    from uavrl.shell.runs import RunFolder
    from uavrl.solvers import baseline

    seen: list[torch.Tensor] = []
    real = objective.evaluate_designs

    def spy(curve, params, *args, **kwargs):
        seen.append(torch.as_tensor(params).clone())
        return real(curve, params, *args, **kwargs)

    monkeypatch.setattr(objective, "evaluate_designs", spy)
    plan = baseline.prepare(compose("optimize", [*overrides, *TINY]))
    assert baseline.run(plan, RunFolder(tmp_path), False) == 0
    return json.loads((tmp_path / "result.json").read_text()), torch.cat(seen)


@pytest.mark.parametrize("search,fixed", [("a", {"b": 3000.0, "tau": 700.0}), ("b", {"a": 2510.0, "tau": 1000.0})])
def test_a_solver_never_changes_an_unsearched_parameter(tmp_path, monkeypatch, search, fixed):
    """Every evaluated design keeps the unsearched parameters at their curve.* values; with a fixed,
    a <= b is kept by raising b (the box lets b go down to 50 m), never by moving a."""
    overrides = [
        "optimizer=random",
        "problem=P2",
        "curve=oval",
        f"curve.search=[{search}]",
        "budget=12",
        "validate=2",
        *(f"curve.{k}={v}" for k, v in fixed.items() if k != "a" or search != "a"),
    ]
    result, designs = _optimize(tmp_path, monkeypatch, overrides)
    names = ["a", "b", "tau"]
    assert designs.shape == (12, 3)
    for k, v in fixed.items():
        assert bool((designs[:, names.index(k)] == v).all()), (k, designs)
    j = names.index(search)
    assert len(torch.unique(designs[:, j])) > 6  # the searched one moves
    assert bool((designs[:, 0] <= designs[:, 1]).all())
    assert result["searched"] == [search] and list(result["design"]) == names
    assert all(result["design"][k] == v for k, v in fixed.items())


def test_the_environment_moves_only_searched_parameters():
    """TD3's environment: actions of S = len(curve.search) dimensions; tau and b never move."""
    from uavrl.envs import DesignEnv
    from uavrl.configuration.experiment import build_problem
    from uavrl.solvers.objective import Objective, search_spec

    cfg = compose(
        "train", ["curve=oval", "curve.search=[a]", "curve.b=3500", "curve.tau=600", "env.grid_n=11", "env.dt=5"]
    )
    phys = build_physics(cfg)
    env = DesignEnv(Objective(phys, build_problem(cfg), search_spec(phys, settings_env(cfg))), batch_size=(4,))
    assert env.action_spec.shape == (4, 1) and env.observation_spec["observation"].shape == (4, 1)
    td = env.reset()
    g = torch.Generator().manual_seed(0)
    for _ in range(3):
        td["action"] = torch.rand(4, 1, generator=g) * 2 - 1
        td = env.step(td)["next"]
        assert bool((td["params"][:, 1] == 3500.0).all()) and bool((td["params"][:, 2] == 600.0).all())
    assert len(torch.unique(td["params"][:, 0])) > 1


def settings_env(cfg):
    from uavrl.configuration.config import settings
    from uavrl.envs.env_settings import EnvSettings

    return settings(EnvSettings, cfg.env, "env")


def test_frontier_and_scan_grid_only_the_searched_parameters():
    """A dense front (and the scan's coarse grid) over curve.search=[tau]: n designs, all at curve.a, curve.b."""
    from uavrl.solvers.front import dense_front

    phys = build_physics(
        compose(
            "frontier",
            ["curve=oval", "curve.search=[tau]", "curve.box.tau=[200,1800]", "coverage.grid_n=11", "coverage.dt=5"],
        )
    )
    seen = []

    def evaluate(params):
        seen.append(params)
        return torch.zeros(len(params)).numpy(), torch.zeros(len(params)).numpy()

    points = dense_front(phys.space, 5, evaluate)
    assert points.params.tolist() == [[2510.0, 4000.0, t] for t in (200.0, 600.0, 1000.0, 1400.0, 1800.0)]


def test_p2_with_tau_searched_runs_end_to_end(tmp_path, capsys):
    """``python -m uavrl.optimize problem=P2 curve=oval curve.search=[a,b,tau]`` (its main, in this
    process): P2 as eq. (15) states it, min over tau, a, b."""
    from uavrl.optimize import main

    code = main(
        [
            "problem=P2",
            "curve=oval",
            "curve.search=[a,b,tau]",
            "optimizer=cmaes",
            "budget=8",
            "validate=3",
            *TINY,
            f"hydra.run.dir={tmp_path / 'run'}",
        ]
    )
    out = capsys.readouterr()
    assert code == 0, out.err[-2000:]
    r = json.loads((tmp_path / "run" / "result.json").read_text())
    assert r["searched"] == ["a", "b", "tau"] and list(r["design"]) == ["a", "b", "tau"]
    assert r["evaluations"] == 8
    taus = {c["tau"] for c in r["candidates"]}
    assert len(taus) > 1 and all(100.0 <= t <= 4000.0 for t in taus)
    assert "tau=" in out.out  # the summary line names the period


def test_time_steps_are_checked_against_the_shortest_period_a_search_meets():
    """coverage.dt (steady window) and energy.dt must fit the shortest tau of the design and of the
    searched box: with tau searched down to 100 s, a spiral's steady window is 400 s long."""
    base = ["curve=spiral", "coverage.window=steady", "coverage.dt=500"]
    build_physics(compose("optimize", base))  # tau = 1000 s: a 4000 s window
    with pytest.raises(ConfigError, match=r"coverage.dt=500 is out of range: .* = 400 \(s\)"):
        build_physics(compose("optimize", [*base, "curve.search=[k,zeta,tau]"]))
    with pytest.raises(ConfigError, match="energy.dt=150 is out of range"):
        build_physics(compose("optimize", ["curve=spiral", "energy.dt=150", "curve.search=[k,zeta,tau]"]))
    build_physics(
        compose("optimize", ["curve=spiral", "energy.dt=150", "curve.search=[k,zeta,tau]", "curve.box.tau=[150,4000]"])
    )
    with pytest.raises(ConfigError, match=r"coverage.dt=5 is out of range: .* \(horizon\) = 4 \(s\)"):
        build_physics(compose("optimize", ["coverage.dt=5", "coverage.horizon=4"]))


def test_a_designs_file_without_tau_is_at_curve_tau(tmp_path):
    from uavrl.configuration.designs import load_designs

    phys = build_physics(compose("evaluate", ["curve=oval", "curve.tau=640"]))
    path = tmp_path / "d.csv"
    path.write_text("b,a\n3000,1000\n4000,0\n")
    assert load_designs(path, phys.curve, default=phys.design).tolist() == [
        [1000.0, 3000.0, 640.0],
        [0.0, 4000.0, 640.0],
    ]
    path.write_text("tau,b,a\n300,3000,1000\n")
    assert load_designs(path, phys.curve, default=phys.design).tolist() == [[1000.0, 3000.0, 300.0]]


@pytest.mark.parametrize("case,names", [("P1_tau", ("k", "zeta", "tau")), ("P2_tau", ("a", "b", "tau"))])
def test_compare_cases_with_tau_searched(case, names):
    """conf/case/P1_tau.yaml, P2_tau.yaml: the jobs of uavrl.compare search tau too."""
    phys = build_physics(compose("compare", [f"case={case}", "solver=cmaes"]))
    assert phys.space.names == names


def test_parameter_ranges_at_their_edges_and_the_first_bad_one_named():
    # open and closed ends, a bound from the cell, NaN and inf; two bad parameters: the first is named,
    # in its first bad design
    from uavrl.physics import Scenario, make_curve

    spiral, oval = make_curve("spiral", Scenario()), make_curve("oval", Scenario())
    spiral.check_params(torch.tensor([[0.77, 0.0, 1000.0]]))  # zeta >= 0: closed at 0
    oval.check_params(torch.tensor([[2000.0, 4000.0, 1000.0]]))  # b <= rho: closed at the rim
    for design, needle in [
        ([0.0, 1.0, 1000.0], "curve.k=0 is out of range: allowed > 0"),
        ([0.77, -1e-9, 1000.0], "curve.zeta=-1e-09 is out of range: allowed >= 0"),
        ([0.77, 1.0, math.nan], "curve.tau=nan is out of range"),
        ([0.77, math.inf, 1000.0], "curve.zeta=inf is out of range"),
    ]:
        with pytest.raises(ConfigError, match=re.escape(needle)):
            spiral.check_params(torch.tensor([design]))
    with pytest.raises(
        ConfigError, match=re.escape("curve.b=4000.5 is out of range: allowed > 0 and <= scenario.rho = 4000")
    ):
        oval.check_params(torch.tensor([[2000.0, 4000.5, 1000.0]]))
    rows = torch.tensor([[0.77, 1.0, 1000.0], [0.77, -1.0, -5.0], [-1.0, -2.0, 1000.0]])
    with pytest.raises(ConfigError, match=re.escape("design row 2: curve.k=-1 is out of range")):
        spiral.check_params(rows)
    with pytest.raises(ConfigError, match=re.escape("design row 1: curve.zeta=-1 is out of range")):
        spiral.check_params(rows[:2])
