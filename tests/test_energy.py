"""Propulsion power: eq. (8) against the closed forms (13) and (16), and the averaging methods."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from uavrl.physics import make_curve, oval_power_eq16, power_eq8, spiral_power_eq13

F64 = torch.float64
TAU = 1000.0  # s: Table 1's flight period, the default curve.tau
spiral_params = st.tuples(st.floats(0.2, 3.0), st.floats(0.0, 80.0))


@settings(max_examples=40, deadline=None)
@given(p=spiral_params, u=st.floats(1e-4, 1.0))
def test_eq13_equals_eq8_on_the_spiral(scenario, p, u):
    # Both are exact expressions of the same quantity in float64; only rounding separates them.
    sp = make_curve("spiral", scenario)
    k, zeta = (torch.tensor(x, dtype=F64) for x in p)
    t = torch.tensor(u * TAU, dtype=F64)
    kin = sp.leg_polar(torch.stack((k, zeta)), t / TAU, 1.0 / TAU, True).to_cartesian()
    for kinetic in (True, False):
        p8 = power_eq8(kin, scenario, kinetic)
        p13 = spiral_power_eq13(t, k, zeta, TAU, scenario, kinetic)
        assert torch.allclose(p8, p13, rtol=1e-9, atol=1e-9 * (1 + abs(float(p13))))


@settings(max_examples=30, deadline=None)
@given(q=st.floats(50.0, 4000.0), traverse=st.sampled_from(["continuous", "jump"]))
def test_eq16_equals_eq8_on_rings(scenario, q, traverse):
    # A ring a = b is flown at constant speed 2 pi q / tau: eq. (16) is then exact.
    ov = make_curve("oval", scenario, traverse=traverse)
    p = torch.tensor([[q, q]], dtype=F64)
    exact = ov.average_power(p, "exact", 1.0)
    closed = oval_power_eq16(torch.tensor(q, dtype=F64), TAU, scenario)
    eq16 = ov.average_power(p, "eq16", 1.0)
    assert torch.allclose(exact, closed, rtol=1e-10) and torch.allclose(eq16, closed, rtol=1e-10)


def test_ring_at_cell_edge_is_104_15_w(scenario):
    # The paper quotes 104 W for the ring; eq. (16) at q = rho with Table 1 and g = 9.81 gives 104.153 W.
    ov = make_curve("oval", scenario)
    p = ov.average_power(torch.tensor([[scenario.rho, scenario.rho]], dtype=F64), "exact")
    assert abs(float(p) - 104.15) < 0.005


def test_eq16_ignores_the_radial_speed_of_real_ovals(scenario):
    # For a < b the UAV also moves radially: eq. (8) on the true curve differs from eq. (16).
    ov = make_curve("oval", scenario)
    p = torch.tensor([[2510.0, 4000.0]], dtype=F64)
    assert abs(float(ov.average_power(p, "exact") - ov.average_power(p, "eq16"))) > 1.0


@settings(max_examples=40, deadline=None)
@given(p=spiral_params, dt=st.sampled_from([0.5, 1.0, 5.0]))
def test_spiral_cycle_never_below_level_flight_minimum(scenario, p, dt):
    # Pointwise c1 v^3 + c2/v (1 + bend) >= min_v (c1 v^3 + c2/v); so is every average of it.
    sp = make_curve("spiral", scenario)
    avg = sp.average_power(torch.tensor([p], dtype=F64), "cycle", dt)
    assert float(avg) >= scenario.level_flight_min_power * (1 - 1e-12)


@settings(max_examples=40, deadline=None)
@given(
    a=st.floats(1.0, 4000.0),
    frac=st.floats(0.0, 1.0),
    method=st.sampled_from(["exact", "eq16"]),
    traverse=st.sampled_from(["continuous", "jump"]),
)
def test_oval_never_below_level_flight_minimum(scenario, a, frac, method, traverse):
    # continuous: m A.V sums to zero over the closed lap (quarters cancel pairwise); jump: it is >= 0.
    b = a + frac * (scenario.rho - a)
    ov = make_curve("oval", scenario, traverse=traverse)
    avg = ov.average_power(torch.tensor([[a, b]], dtype=F64), method, 1.0)
    assert float(avg) >= scenario.level_flight_min_power * (1 - 1e-12)


def test_paper_p1_leg_average_falls_below_the_physical_minimum(scenario):
    # The paper's P1 optimum (98.3 W) is below min_v P = 99.84 W: only the open-leg m A.V term
    # (kinetic energy lost from the infinite speed at the centre) can do that.
    sp = make_curve("spiral", scenario)
    p = torch.tensor([[0.77, 13.4163]], dtype=F64)
    assert float(sp.average_power(p, "leg", 1.0)) < scenario.level_flight_min_power
    assert float(sp.average_power(p, "cycle", 1.0)) > scenario.level_flight_min_power


def _h(s: float, n: int) -> float:
    j = torch.arange(1, n + 1, dtype=F64)
    return float((j**-s).sum())


def test_leg_integral_diverges_like_minus_one_over_dt(scenario):
    # Radial spiral (zeta = 0): m A.V = -m rho^2 / (8 t^2 tau) exactly, so the leg mean minus the
    # cycle mean is -m rho^2 H_2(n) / (8 tau^2 dt) with n = tau/dt samples: -> -infinity as dt -> 0.
    sp = make_curve("spiral", scenario)
    s = scenario
    for dt in (1.0, 0.1, 0.01):
        n = round(TAU / dt)
        p = torch.tensor([[1.0, 0.0]], dtype=F64)
        diff = float(sp.average_power(p, "leg", dt) - sp.average_power(p, "cycle", dt))
        assert diff == pytest.approx(-s.m * s.rho**2 * _h(2, n) / (8 * TAU**2 * dt), rel=1e-9)
    # The paper's P1 design: same law, dt (leg - cycle) -> -m rho^2 pi^2 / (48 tau^2) = -32.9 W s.
    # The zeta term adds a finite part F (|F| < 10 W), i.e. < 0.03 % of the limit at dt = 1e-3.
    p = torch.tensor([[0.77, 13.4163]], dtype=F64)
    dt = 1e-3
    diff = float(sp.average_power(p, "leg", dt) - sp.average_power(p, "cycle", dt)) * dt
    assert diff == pytest.approx(-s.m * s.rho**2 * math.pi**2 / (48 * TAU**2), rel=3e-4)


def test_cycle_mean_still_grows_like_one_over_sqrt_dt(scenario):
    # Radial spiral: |V| = rho / (2 sqrt(t tau)), so the c1 |V|^3 part of the mean is
    # A H_{3/2}(n) / sqrt(dt) with A = c1 (rho^2/(4 tau))^{3/2} / tau; the c2/|V| part converges.
    # Between dt = 1e-2 and 1e-3 the growth matches A zeta(3/2) (1/sqrt(dt1) - 1/sqrt(dt2)) to the
    # tail of H_{3/2} (2/sqrt(n) < 0.3 %) and the O(dt) change of the smooth part (< 0.1 %).
    s = scenario
    sp = make_curve("spiral", s)
    p = torch.tensor([[1.0, 0.0]], dtype=F64)
    big, small = 1e-2, 1e-3
    growth = float(sp.average_power(p, "cycle", small) - sp.average_power(p, "cycle", big))
    a = s.c1 * (s.rho**2 / (4 * TAU)) ** 1.5 / TAU * 2.612375348685488
    assert growth == pytest.approx(a * (small**-0.5 - big**-0.5), rel=1e-2)
    assert growth > 10.0


def test_default_methods_and_bad_choice(scenario):
    assert make_curve("spiral", scenario).resolve_method("default") == "cycle"
    assert make_curve("oval", scenario).resolve_method("default") == "exact"
    from uavrl.core.errors import ConfigError

    with pytest.raises(ConfigError, match="energy.method"):
        make_curve("spiral", scenario).resolve_method("eq16")
