"""The free-form family ``curve=fourier`` (issue 14, item 4): each UAV its own closed Fourier path."""

import math

import numpy as np
import pytest
import torch

from uavrl.configuration.config import compose
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import build_physics
from uavrl.physics import CoverageSpec, EnergySpec, Scenario, evaluate_designs, make_curve
from uavrl.physics.energy import oval_power_eq16
from uavrl.physics.flight import flight_envelope

F64 = torch.float64


def physics(*overrides: str, config: str = "evaluate"):
    return build_physics(compose(config, ["curve=fourier", *overrides]))


def random_design(curve, seed: int = 0, scale: float = 600.0) -> torch.Tensor:
    """Centres and terms drawn in [-scale, scale] m, tau from the design; inside the cell for N <= 5,
    K <= 3 (at most 2 K + 1 terms of 2 x 600 m)."""
    g = torch.Generator().manual_seed(seed)
    d = curve.default_design().clone()
    d[0, :-1] = (torch.rand(curve.dim - 1, generator=g, dtype=F64) * 2 - 1) * scale
    return d


def ring(curve, radii, tau: float = 1000.0) -> torch.Tensor:
    """UAV i on the ring of radius radii[i] with the oval's delay schedule (phase 2 pi i/N)."""
    d = torch.zeros(1, curve.dim, dtype=F64)
    n, block = curve.scenario.N, curve.block
    for i, r in enumerate(radii):
        phi = 2 * math.pi * (i + 1) / n
        d[0, i * block + 2 : i * block + 6] = torch.tensor(
            [r * math.cos(phi), r * math.sin(phi), -r * math.sin(phi), r * math.cos(phi)], dtype=F64
        )
    d[0, -1] = tau
    return d


def test_the_design_space_is_n_times_4k_plus_2_and_tau():
    for n, k in ((5, 3), (3, 2), (1, 1)):
        c = make_curve("fourier", Scenario(N=n), harmonics=k)
        assert c.dim == n * (4 * k + 2) + 1 and c.param_names[-1] == "tau"
        assert c.own_names == c.param_names[:-1]
    p = physics()
    assert p.space.dim == 70 and p.curve.describe() == {"harmonics": "3", "ring": "2600"}


def test_velocity_and_acceleration_are_the_exact_derivatives():
    """Central differences with h = 1e-3 s err by at most h^2/6 max|f'''| per coordinate, and a
    coordinate's m-th derivative is at most sum_k (k w)^m (|a_k| + |b_k|); plus the rounding of
    positions ~ 1e-13 m / h."""
    c = make_curve("fourier", Scenario())
    d = random_design(c, 1)
    d[0, -1] = 300.0  # a short period: large derivatives
    t = torch.linspace(3.0, 600.0, 97, dtype=F64)
    h = 1e-3
    kin = c.kinematics(d, t, derivatives=True)
    plus, minus = c.kinematics(d, t + h, derivatives=True), c.kinematics(d, t - h, derivatives=True)
    _, a, b = c.terms(d)
    rate = 2 * math.pi / 300.0 * torch.arange(1, 4, dtype=F64)  # k w, rad/s

    def bound(m: int) -> torch.Tensor:  # (N, 2): per UAV and coordinate
        return h**2 / 6 * ((a.abs() + b.abs())[0] * rate[None, :, None] ** m).sum(1) + 1e-10 / h

    vel_err = ((plus.pos - minus.pos) / (2 * h) - kin.vel).abs().amax(2)[0]
    acc_err = ((plus.vel - minus.vel) / (2 * h) - kin.acc).abs().amax(2)[0]
    assert bool((vel_err <= bound(3)).all()) and bool((acc_err <= bound(4)).all())
    assert float(vel_err.max()) > 0  # the differences are real numbers, not the same arithmetic
    assert torch.equal(c.positions(d, t), kin.pos)  # the positions-only path is the same arithmetic


@pytest.mark.parametrize("tau", [1000.0, 400.0])
def test_a_circle_is_the_oval_family_with_a_equal_b(tau):
    """The default design (ring 2600 m, UAV i delayed by i tau/N) against curve=oval a = b = 2600 m,
    schedule=delay, at the same period: positions to 1e-9 m (cos/sin of different but equal angles),
    the power to 1e-9 relative, and the same P_c and T_max maps."""
    f = make_curve("fourier", Scenario())
    o = make_curve("oval", Scenario())
    fd = f.default_design().clone()
    fd[0, -1] = tau
    od = torch.tensor([[2600.0, 2600.0, tau]], dtype=F64)
    t = torch.arange(0.0, 2 * tau, 0.37, dtype=F64)
    assert float((f.positions(fd, t) - o.positions(od, t)).abs().max()) < 1e-9
    spec = CoverageSpec(grid_n=31, dt=1.0)
    a, b = evaluate_designs(f, fd, EnergySpec(), spec), evaluate_designs(o, od, EnergySpec(), spec)
    assert float(a.avg_power_w[0]) == pytest.approx(float(b.avg_power_w[0]), rel=1e-9)
    # a ring has no radial speed: eq. (16) is its exact power
    assert float(a.avg_power_w[0]) == pytest.approx(
        float(oval_power_eq16(torch.tensor(2600.0, dtype=F64), tau, f.scenario)), rel=1e-9
    )
    assert torch.equal(a.cov.pc, b.cov.pc) and torch.equal(a.cov.tmax, b.cov.tmax)


def test_the_power_is_the_mean_over_the_uavs_of_their_own_paths():
    """Five rings of different radii: each UAV's power is eq. (16) at its radius; the family reports
    their mean (not one UAV's, not the largest)."""
    c = make_curve("fourier", Scenario())
    radii = [900.0, 1500.0, 2100.0, 2700.0, 3300.0]
    p = float(c.average_power(ring(c, radii)))
    each = [float(oval_power_eq16(torch.tensor(r, dtype=F64), 1000.0, c.scenario)) for r in radii]
    assert p == pytest.approx(sum(each) / 5, rel=1e-9)
    assert max(each) - min(each) > 10.0  # the radii matter: the mean is no accident


def test_the_radius_bound_holds_where_the_farthest_point_lies_between_samples():
    """An off-centre circle, centre (3000, 0) m and radius 200 m (K = 1, 64 check samples a period),
    phased so that its farthest point (3200 m from the cell's centre) falls midway between two check
    samples: the samples alone read 3199.774 m, so the between-samples margin h^2 max|f''| / 8 (with
    max|f''| <= 2 (Vb^2 + Qb Ab)) must carry the bound over 3200 m (it reads 3200.154 m). Guards that
    margin halved (``/ 4.0`` -> ``/ 8.0`` gives 3199.964 m: 'certified' below the true largest radius)."""
    c = make_curve("fourier", Scenario(), harmonics=1)
    phi = -math.pi / 64  # half a check step behind: the peak at w t = pi / 64
    cx, r = 3000.0, 200.0
    d = torch.zeros(1, c.dim, dtype=F64)
    for i in range(c.scenario.N):  # every UAV on the same circle: x = cx + r cos(w t + phi), y = r sin(w t + phi)
        d[0, i * c.block : (i + 1) * c.block] = torch.tensor(
            [cx, 0.0, r * math.cos(phi), -r * math.sin(phi), r * math.sin(phi), r * math.cos(phi)], dtype=F64
        )
    d[0, -1] = 1000.0
    t = torch.linspace(0.0, 1000.0, 200_001, dtype=F64)
    dense = torch.sqrt((c.positions(d, t) ** 2).sum(-1)).amax(-1)[0]
    assert torch.allclose(dense, torch.full_like(dense, cx + r), rtol=1e-9)  # the path is the circle meant
    bound = c.radius_bound(d)[0]
    assert bool((bound >= cx + r).all()), bound
    assert bool((bound <= (cx + r) * 1.001).all())  # and tight: the margin is of order h^2, not a guess


def test_the_radius_bound_certifies_and_projection_keeps_every_uav_over_the_cell():
    """radius_bound >= the largest radius on 20 000 samples of the period, within 2 % of it; a
    design far outside is scaled in (bound <= rho, the path's shape kept: positions scale by one
    factor per UAV), one inside is left as it is, and a UAV with an unsearched term is not moved."""
    c = make_curve("fourier", Scenario())
    t = torch.linspace(0.0, 1000.0, 20_000, dtype=F64)
    for seed in range(4):
        d = random_design(c, seed, scale=900.0)
        true = torch.sqrt((c.positions(d, t) ** 2).sum(-1)).amax(-1)[0]
        bound = c.radius_bound(d)[0]
        assert bool((bound >= true).all()) and bool((bound <= 1.02 * true).all())
    big = random_design(c, 7, scale=3000.0)
    assert bool((c.radius_bound(big) > c.scenario.rho).any())
    moved = c.project(big)
    assert bool((c.radius_bound(moved) <= c.scenario.rho * (1 + 1e-12)).all())
    assert bool(c.feasible(moved).all())
    ratio = moved[0, :-1].reshape(5, -1) / big[0, :-1].reshape(5, -1)
    assert torch.allclose(ratio, ratio[:, :1].expand_as(ratio), rtol=1e-12)  # one factor per UAV
    inside = random_design(c, 3, scale=300.0)
    assert torch.equal(c.project(inside), inside)
    kept = c.project(big, fixed=frozenset({"by2_1"}))  # UAV 1 has an unsearched term
    assert torch.equal(kept[0, : c.block], big[0, : c.block])
    assert not torch.equal(kept[0, c.block : 2 * c.block], big[0, c.block : 2 * c.block])


def _coef_override(values) -> str:
    return "curve.coef=[" + ",".join(f"{v:g}" for v in values) + "]"


def test_bad_coefficients_are_one_line():
    """A path leaving the cell, a UAV that stops, NaN, a list of the wrong length."""
    c = make_curve("fourier", Scenario())
    coef = [float(x) for x in c.default_design()[0, :-1].reshape(5, -1)[:, 2:].reshape(-1)]
    far = list(coef)
    far[0:4] = [1.7 * x for x in far[0:4]]  # UAV 1 on a ring of 1.7 x 2600 m: outside the 4000 m cell
    with pytest.raises(ConfigError, match=r"UAV 1's path leaves the cell: it reaches .* allowed <= scenario.rho"):
        physics(_coef_override(far))
    stop = list(coef)
    stop[12:24] = [0.0] * 12  # UAV 2 at rest at its centre
    with pytest.raises(ConfigError, match=r"UAV 2 stops \(speed 0 m/s .*infinite power"):
        physics(_coef_override(stop))
    with pytest.raises(ConfigError, match=r"curve.coef has 3 values for the 60 parameters ax1_1 ... by3_5"):
        physics("curve.coef=[1,2,3]")
    nan = [*coef[:5], float("nan"), *coef[6:]]
    with pytest.raises(ConfigError, match=r"curve.coef\[5\]=nan must be a finite number"):
        physics("curve.coef=[" + ",".join("nan" if math.isnan(v) else f"{v:g}" for v in nan) + "]")
    with pytest.raises(ConfigError, match=r"curve.per_uav=\[T\] is refused for curve=fourier"):
        physics("curve.per_uav=[T]")
    with pytest.raises(ConfigError, match=r"curve.harmonics=0 is out of range"):
        physics("curve.harmonics=0")


def test_a_bad_design_exits_2(tmp_path, capsys):
    from uavrl.evaluate import main

    far = [4000.0] * 60
    assert main(["curve=fourier", _coef_override(far), f"hydra.run.dir={tmp_path / 'run'}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "leaves the cell" in err[0]
    assert not (tmp_path / "run").exists()


def test_search_groups_and_the_limits_that_bind_by_default():
    p = physics("curve.search=[center,tau]", config="optimize")
    assert p.space.dim == 11 and p.space.names[-1] == "tau" and p.space.names[:2] == ("cx1", "cy1")
    with pytest.raises(ConfigError, match=r"unknown parameter 'k' of curve=fourier; allowed cx1, .*center / coef"):
        physics("curve.search=[k]", config="optimize")
    with pytest.raises(ConfigError, match=r"'cx1' is listed twice"):
        physics("curve.search=[center,cx1]", config="optimize")
    assert p.flight.enforce is True
    assert physics("flight.enforce=false").flight.enforce is False
    assert build_physics(compose("evaluate", ["curve=spiral"])).flight.enforce is False
    # a solver moves only the searched: the unsearched coefficients stay at their curve.* values
    x = torch.rand(9, p.space.dim, generator=torch.Generator().manual_seed(0), dtype=F64)
    lo, hi = p.space.box
    designs = p.space.project(p.space.expand(lo + (hi - lo) * x))
    unsearched = [j for j, n in enumerate(p.curve.param_names) if n not in p.space.names]
    assert torch.equal(designs[:, unsearched], p.design.expand(9, -1)[:, unsearched])


def test_the_envelope_of_a_ring_is_its_speed_and_turn():
    """A ring of radius r in tau s: speed 2 pi r/tau, normal acceleration v^2/r (to the sampling's
    turn-rate estimate: exact for a circle), radius r."""
    c = make_curve("fourier", Scenario())
    d = ring(c, [1000.0, 2000.0, 2000.0, 2000.0, 3000.0], tau=500.0)
    env = flight_envelope(c, d)
    v_lo, v_hi = 2 * math.pi * 1000.0 / 500.0, 2 * math.pi * 3000.0 / 500.0
    assert float(env["speed_min_mps"][0]) == pytest.approx(v_lo, rel=1e-9)
    assert float(env["speed_max_mps"][0]) == pytest.approx(v_hi, rel=1e-9)
    a_n = max(v_lo**2 / 1000.0, v_hi**2 / 3000.0)
    assert float(env["load_factor_max"][0]) == pytest.approx(math.sqrt(1 + (a_n / 9.81) ** 2), rel=1e-6)
    assert float(env["radius_max_m"][0]) == pytest.approx(3000.0, rel=1e-9)


def test_cmaes_starts_at_the_design_and_goes_separable_for_large_d(monkeypatch):
    import cma

    from uavrl.solvers.objective import BudgetSpent
    from uavrl.optimizers import make_optimizer
    from uavrl.optimizers.library import CmaesConfig

    seen = []
    real = cma.CMAEvolutionStrategy

    def spy(x0, sigma, opts):
        seen.append((np.array(x0), dict(opts)))
        return real(x0, sigma, opts)

    monkeypatch.setattr(cma, "CMAEvolutionStrategy", spy)

    def f(x):
        raise BudgetSpent

    start = np.linspace(0.1, 0.9, 31)
    for cfg, dim, x0, diagonal in (
        (CmaesConfig(name="cmaes", start="design"), 31, start, True),
        (CmaesConfig(name="cmaes"), 31, np.full(31, 0.5), True),
        (CmaesConfig(name="cmaes", start="design"), 3, start[:3], False),
        (CmaesConfig(name="cmaes", separable="on"), 3, np.full(3, 0.5), True),
    ):
        seen.clear()
        with pytest.raises(BudgetSpent):
            make_optimizer(cfg, dim, 0, start=start[:dim]).run(f)
        assert np.array_equal(seen[0][0], x0)
        assert seen[0][1].get("CMA_diagonal", False) is diagonal


def test_a_search_pays_for_each_second_outside_binding_limits():
    """With flight.enforce (the fourier default) every solver minimises objective + FLIGHT_PENALTY x
    the time outside (s per period); within the limits nothing is added, and P4 adds its own
    lambda_c x violations on top."""
    from uavrl.solvers.objective import Objective
    from uavrl.problems.base import FLIGHT_PENALTY
    from uavrl.configuration.experiment import build_problem

    cfg = compose("optimize", ["curve=fourier", "problem=P4", "problem.t_th=1000", "env.grid_n=11", "env.dt=10"])
    phys, problem = build_physics(cfg), build_problem(cfg)
    c = phys.curve
    slow = ring(c, [2600.0] * 5)  # 16.3 m/s: within
    fast = ring(c, [2600.0] * 5, tau=150.0)  # 108.9 m/s > v_max = 100 m/s: outside all period long
    scores = Objective(phys, problem, CoverageSpec(grid_n=11, dt=10.0))(torch.cat((slow, fast)))
    assert scores["flight_outside_s"][0] == 0.0 and scores["flight_outside_s"][1] == pytest.approx(150.0)
    assert not bool(scores["feasible"][1]) and bool(scores["feasible"][0])
    ro = problem.reward_objective(scores)
    assert torch.equal(
        ro,
        scores["avg_power_w"]
        + FLIGHT_PENALTY * scores["flight_outside_s"]
        + problem.config.lambda_c * scores["violations"],
    )
    assert FLIGHT_PENALTY == 100.0
    loose = physics("flight.enforce=false", "problem=P4", config="optimize")
    assert not loose.flight.enforce
    free = Objective(loose, problem, CoverageSpec(grid_n=11, dt=10.0))(fast)
    assert free["flight_outside_s"][0] == 0.0 and bool(free["feasible"][0])  # limits that do not bind cost nothing


def test_grids_over_the_free_form_family_are_refused_with_what_to_do_instead(tmp_path, capsys):
    """41^70 designs cannot be gridded: the one line says so instead of 'use scan.n <= 1'."""
    from uavrl.shell.resources import grid_hint
    from uavrl.scan import main

    assert grid_hint("scan.n", 462, 3, "x") == "use scan.n <= 462"
    assert grid_hint("scan.n", 2, 3, "x") == "use scan.n <= 2"
    assert grid_hint("scan.n", 1, 70, "do y") == "not even 2 points per parameter fit 70 searched parameters: do y"
    assert main(["curve=fourier", "problem=P1", f"hydra.run.dir={tmp_path / 'run'}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(
        "not even 2 points per parameter fit 70 searched parameters: search fewer (curve.search) or use uavrl.optimize"
    ), err


def test_nsga2_can_start_around_the_design():
    """pareto.start=design: the first population is the design itself and Gaussian steps of
    pareto.spread x the box around it, inside the box."""
    from uavrl.solvers.front import first_population

    p = physics("curve.search=[center,coef,tau]", config="optimize")
    x = first_population(p.space, 40, 0.01, seed=3)
    lo, hi = (b.numpy() for b in p.space.box)
    centre = p.space.restrict(p.design)[0].numpy()
    assert x.shape == (40, 71) and np.array_equal(x[0], centre)
    assert bool(((x >= lo) & (x <= hi)).all())
    steps = (x[1:] - centre) / (hi - lo)
    # spread 0.01 of the box: the std of 39 x 71 draws is 0.01 +- 1.3e-4 (1 sigma); nothing is clipped here
    assert 0.0095 < float(steps.std()) < 0.0105
    assert np.array_equal(first_population(p.space, 40, 0.01, seed=3), x)


def test_a_ring_beyond_the_cell_names_its_bound():
    # curve.ring's upper bound is the cell radius: the message says so, with the value in force
    with pytest.raises(
        ConfigError, match=r"^curve.ring=5000 is out of range: allowed >= 0 and <= scenario.rho = 4000 \(m\)$"
    ):
        make_curve("fourier", Scenario(), ring=5000)
    with pytest.raises(
        ConfigError, match=r"^curve.ring=-1 is out of range: allowed >= 0 and <= scenario.rho = 3000 \(m\)$"
    ):
        make_curve("fourier", Scenario(rho=3000.0), ring=-1)
    assert make_curve("fourier", Scenario(rho=3000.0), ring=3000).settings["ring"] == 3000.0


def test_the_reach_of_a_search_box_is_its_worst_corner():
    """box_reach is exact, not a bound: at every sample the largest radius over the box is at a
    corner of the box (x and y are each linear in the parameters), so it equals the largest sampled
    radius (what check_design reads) over the 2^3 corners of a box of cx1, cy1, ax1_1."""
    import itertools

    p = physics("curve.search=[cx1,cy1,ax1_1,tau]", config="optimize")
    curve, box, cols = p.curve, p.space.full_box, [0, 1, 2]
    searched = torch.tensor([n not in p.space.fixed for n in curve.param_names])
    corners = p.design.repeat(8, 1)
    for r, ends in enumerate(itertools.product((0, 1), repeat=3)):
        for j, e in zip(cols, ends):
            corners[r, j] = box[e, j]
    radius = curve._violations(corners)[1].amax(0)  # (N,): each UAV's largest over the corners
    assert torch.allclose(curve.box_reach(p.design, box, searched), radius, rtol=1e-12, atol=0.0)
    assert float(radius[0]) > 4000.0  # UAV 1 leaves the cell; the others fly their 2600 m ring (to rounding)
    assert torch.allclose(radius[1:], torch.full_like(radius[1:], 2600.0), rtol=1e-12, atol=0.0)


def test_a_box_that_flies_a_partly_searched_uav_out_of_the_cell_is_refused_before_the_run(tmp_path, capsys):
    """curve.search=[cx1,tau] moves UAV 1's centre over curve.box.center=[-2000,2000] with its
    2600 m ring fixed (so project never scales it back): a solver reaches 4600 m > rho. Refused in
    validation naming the box and the box that fits (2600 + 1400 = rho), not mid-run after the run
    folder and a progress bar."""
    from uavrl.optimize import main

    run = tmp_path / "run"
    assert main(["curve=fourier", "curve.search=[cx1,tau]", f"hydra.run.dir={run}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavrl.optimize: error: curve.box.center=[-2000,2000]: "), err
    assert "UAV 1" in err[0] and err[0].endswith(
        "allowed curve.box.center=[-1400,1400] (or search all of that UAV's centre and terms)"
    ), err
    assert not run.exists()
    fits = physics("curve.search=[cx1,tau]", "curve.box.center=[-1400,1400]", config="optimize")
    fits.curve.check_box(fits.space.design, fits.space.full_box, fits.space.fixed)  # the suggestion passes
    wider = physics("curve.search=[cx1,tau]", "curve.box.center=[-1414,1414]", config="optimize")
    with pytest.raises(ConfigError, match=r"curve.box.center=\[-1414,1414\]"):  # and 1 % more does not
        wider.curve.check_box(wider.space.design, wider.space.full_box, wider.space.fixed)
    every = physics("curve.search=[center,coef,tau]", config="optimize")  # fully searched UAVs are projected
    every.curve.check_box(every.space.design, every.space.full_box, every.space.fixed)


@pytest.mark.parametrize(
    "edit, culprit",
    [
        (lambda names: [n for n in names if n != "by2_3"], "column by2_3 is missing"),
        (lambda names: [*names, "bz1_1"], "column bz1_1 is no parameter of curve=fourier"),
        (lambda names: [*names, "cx1"], "column cx1 is given twice"),
    ],
)
def test_a_designs_file_with_a_wrong_column_names_it(tmp_path, edit, culprit):
    """Guards the header compared as a whole: a fourier file one column off listed all 71 names and
    not the one that is missing or extra."""
    from uavrl.configuration.designs import load_designs

    curve = make_curve("fourier", Scenario())
    header = edit(list(curve.param_names))
    f = tmp_path / "d.csv"
    f.write_text(",".join(header) + "\n" + ",".join(["0"] * len(header)) + "\n")
    with pytest.raises(ConfigError) as e:
        load_designs(f, curve)
    line = str(e.value)
    assert "\n" not in line and line.endswith(f"; {culprit}"), line
    assert "cx1,cy1,ax1_1,...,tau (71 columns)" in line  # the allowed names, shortened
