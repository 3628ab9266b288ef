"""Trajectories: eq. (2) and (4) as written, the wrap/traverse/schedule conventions, derivatives."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from uavrl.core.errors import ConfigError
from uavrl.physics import make_curve

F64 = torch.float64
TAU = 1000.0  # s: Table 1's flight period, the default curve.tau
spiral_p = st.tuples(st.floats(0.2, 3.0), st.floats(0.0, 80.0))
oval_p = st.tuples(st.floats(0.0, 4000.0), st.floats(0.0, 1.0)).map(lambda t: (t[0], t[0] + t[1] * (4000.0 - t[0])))
WRAPS = ["period4", "period2", "sawtooth"]
SCHEDULES = ["delay", "rotate", "both"]
TRAVERSES = ["continuous", "jump"]


@pytest.mark.parametrize("tau", [TAU, 400.0])
def test_spiral_first_leg_is_eq2(scenario, tau):
    """UAV i on its first outbound leg: s = ((t - T_i)/tau)^(1/(2k)), position rho s^k e(zeta s + theta_i),
    with T_i = i tau/(N+1) of the design's own tau (the column after k, zeta). Guards the start offsets
    taken from the default tau instead of each design's (spiral.offsets): at tau = 400 s they would
    start UAV i at i 1000/(N+1) s, hundreds of metres off."""
    s = scenario
    sp = make_curve("spiral", s)
    k, zeta = 0.77, 13.4163
    i = torch.arange(1, s.N + 1, dtype=F64)
    T_i, theta = i * tau / (s.N + 1), 2 * math.pi * (i - 1) / s.N
    frac = torch.linspace(0.0, 1.0, 17, dtype=F64)[:-1]
    design = torch.tensor([[k, zeta, tau]], dtype=F64)
    for n in range(s.N):
        t = T_i[n] + frac * tau
        ss = ((t - T_i[n]) / tau) ** (1 / (2 * k))
        want = torch.stack(
            (s.rho * ss**k * torch.cos(zeta * ss + theta[n]), s.rho * ss**k * torch.sin(zeta * ss + theta[n])), -1
        )
        got = sp.positions(design, t)[0, n]
        assert torch.allclose(got, want, atol=1e-9)


def test_oval_first_quarter_is_eq4(scenario):
    # schedule=both is eq. (4) as written: q = a + (b-a)(t-T_i)/(tau/4), angle (pi/2)(t-T_i)/(tau/4) + theta_i.
    s = scenario
    ov = make_curve("oval", s, schedule="both")
    a, b = 900.0, 3100.0
    i = torch.arange(1, s.N + 1, dtype=F64)
    T_i, theta = i * TAU / s.N, 2 * math.pi * i / s.N
    x = torch.linspace(0.0, 1.0, 11, dtype=F64)[:-1]
    for n in range(s.N):
        t = T_i[n] + x * TAU / 4
        q = a + (b - a) * x
        ang = math.pi / 2 * x + theta[n]
        want = torch.stack((q * torch.cos(ang), q * torch.sin(ang)), -1)
        assert torch.allclose(ov.positions(torch.tensor([[a, b]], dtype=F64), t)[0, n], want, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(p=spiral_p, wrap=st.sampled_from(WRAPS))
def test_spiral_stays_in_disk(scenario, p, wrap):
    sp = make_curve("spiral", scenario, wrap=wrap)
    t = torch.linspace(-500.0, 5000.0, 2001, dtype=F64)
    r = sp.positions(torch.tensor([p], dtype=F64), t).norm(dim=-1)
    assert float(r.max()) <= scenario.rho * (1 + 1e-12)


@settings(max_examples=25, deadline=None)
@given(p=oval_p, schedule=st.sampled_from(SCHEDULES), traverse=st.sampled_from(TRAVERSES))
def test_oval_stays_in_disk_between_a_and_b(scenario, p, schedule, traverse):
    ov = make_curve("oval", scenario, schedule=schedule, traverse=traverse)
    t = torch.linspace(0.0, 2000.0, 2001, dtype=F64)
    r = ov.positions(torch.tensor([p], dtype=F64), t).norm(dim=-1)
    assert float(r.max()) <= p[1] * (1 + 1e-12) + 1e-9 and float(r.min()) >= p[0] * (1 - 1e-12) - 1e-9


def _max_step(curve, p, h: float, span: float) -> float:
    t = torch.arange(0.0, span, h, dtype=F64)
    xy = curve.positions(torch.tensor([p], dtype=F64), t)[0]
    return float((xy[:, 1:] - xy[:, :-1]).norm(dim=-1).max())


def spiral_step_bound(rho: float, k: float, zeta: float, du: float) -> float:
    """Displacement bound over a leg-fraction change du: radius rho sqrt(u) is 1/2-Hoelder
    (|sqrt(u1) - sqrt(u2)| <= sqrt(du)); the angle zeta u^a (a = 1/(2k)) moves by at most
    zeta du^a (a <= 1) or zeta a du (a > 1) at radius <= rho; through the centre (sign flip of -Q)
    both points lie within rho sqrt(du) of it."""
    a = 1 / (2 * k)
    ang = zeta * (du**a if a <= 1 else a * du)
    return 2 * rho * math.sqrt(du) + rho * ang


@settings(max_examples=25, deadline=None)
@given(p=spiral_p, wrap=st.sampled_from(["period4", "period2"]))
def test_spiral_moves_continuously(scenario, p, wrap):
    sp = make_curve("spiral", scenario, wrap=wrap)
    h = 0.5
    assert _max_step(sp, p, h, float(sp.period(sp.default_design()))) <= spiral_step_bound(
        scenario.rho, *p, h / TAU
    ) * (1 + 1e-9)


def test_period4_second_half_is_the_first_turned_by_pi(scenario):
    """Legs 2 and 3 fly -Q: the position 2 tau later is the negated one. The angle gains a float64
    pi (psi up to ~70 rad, so its rounding moves a point by ~1e-14 rad x rho ~ 1e-10 m); a pi
    rounded to float32 (8.7e-8 rad off) would move it by up to 8.7e-8 rho ~ 4e-4 m."""
    sp = make_curve("spiral", scenario, wrap="period4")
    p = torch.tensor([[0.77, 13.4163], [0.4, 60.0]], dtype=F64)
    t = torch.linspace(0.0, 1999.0, 4001, dtype=F64)
    first, second = sp.positions(p, t), sp.positions(p, t + 2 * TAU)
    assert float((second + first).abs().max()) < 1e-8


def test_sawtooth_jumps(scenario):
    # The test above can fail: the sawtooth wrap jumps from the edge back to the centre.
    sp = make_curve("spiral", scenario, wrap="sawtooth")
    assert _max_step(sp, (0.77, 13.4163), 0.5, float(sp.period(sp.default_design()))) > 0.9 * scenario.rho


@settings(max_examples=25, deadline=None)
@given(p=oval_p, schedule=st.sampled_from(SCHEDULES))
def test_oval_moves_continuously(scenario, p, schedule):
    # |dZ/dt| = (4/tau) sqrt((b-a)^2 + (pi q/2)^2) <= (4/tau)((b-a) + pi b/2): Lipschitz in time.
    ov = make_curve("oval", scenario, schedule=schedule, traverse="continuous")
    a, b = p
    h = 0.5
    bound = 4 / TAU * ((b - a) + math.pi * b / 2) * h
    assert _max_step(ov, p, h, TAU) <= bound * (1 + 1e-9) + 1e-9


def test_jump_traverse_jumps(scenario):
    ov = make_curve("oval", scenario, traverse="jump")
    assert _max_step(ov, (1000.0, 3000.0), 0.5, TAU) > 1000.0


def test_schedule_both_puts_uavs_on_one_ray(scenario):
    # Delay i tau/N and rotation 2 pi i/N cancel on the continuous oval: all UAVs on one ray.
    ov = make_curve("oval", scenario, schedule="both")
    t = torch.linspace(1.0, 999.0, 50, dtype=F64)
    xy = ov.positions(torch.tensor([[800.0, 3500.0], [2000.0, 2000.0]], dtype=F64), t)
    ang = torch.atan2(xy[..., 1], xy[..., 0])
    spread = torch.remainder(ang - ang[:, :1] + math.pi, 2 * math.pi) - math.pi
    assert float(spread.abs().max()) < 1e-9
    ring = xy[1]
    assert float((ring - ring[:1]).norm(dim=-1).max()) < 1e-6  # the ring: all UAVs in one place


@pytest.mark.parametrize(
    "name,p,opts",
    [
        ("spiral", (0.77, 13.4163), {"wrap": "period4"}),
        ("spiral", (0.4, 50.0), {"wrap": "period2"}),
        ("oval", (1200.0, 3800.0), {"traverse": "continuous"}),
        ("oval", (1200.0, 3800.0), {"traverse": "jump", "schedule": "rotate"}),
    ],
)
def test_derivatives_match_finite_differences(scenario, name, p, opts):
    # Central differences have O(h^2) truncation error; h = 1e-3 s away from joins and the centre.
    c = make_curve(name, scenario, **opts)
    t = torch.tensor([37.3, 260.1, 433.7, 610.9, 1712.4], dtype=F64)
    h = 1e-3
    prm = torch.tensor([p], dtype=F64)
    kin = c.kinematics(prm, t, derivatives=True)
    xp, x0, xm = (c.positions(prm, t + d) for d in (h, 0.0, -h))
    vel_fd = (xp - xm) / (2 * h)
    acc_fd = (xp - 2 * x0 + xm) / h**2
    assert torch.allclose(kin.vel, vel_fd, rtol=1e-5, atol=1e-6)
    assert torch.allclose(kin.acc, acc_fd, rtol=1e-3, atol=1e-4)


@pytest.mark.parametrize(
    "name,p,match",
    [
        ("spiral", (0.0, 1.0), "curve.k=0 is out of range: allowed > 0"),
        ("spiral", (1.0, -1.0), "curve.zeta=-1 is out of range"),
        ("oval", (-1.0, 10.0), "curve.a=-1 is out of range"),
        ("oval", (3000.0, 2000.0), "curve.a=3000 > curve.b=2000"),
        ("oval", (10.0, 5000.0), "curve.b=5000 is out of range"),
    ],
)
def test_bad_parameters_name_the_field(scenario, name, p, match):
    with pytest.raises(ConfigError, match=match):
        make_curve(name, scenario).check_params(torch.tensor([p], dtype=F64))


def test_bad_option_names_the_key(scenario):
    with pytest.raises(
        ConfigError, match="curve.wrap='spin' is not a known option: allowed period4, period2, sawtooth"
    ):
        make_curve("spiral", scenario, wrap="spin")


def _every_convention(name: str) -> list[dict[str, str]]:
    import itertools

    from uavrl.physics.curves import CURVES

    opts = CURVES[name].options
    return [dict(zip(opts, combo)) for combo in itertools.product(*opts.values())]


@pytest.mark.parametrize(
    "name,p",
    [
        ("spiral", ((0.77, 13.4163), (0.35, 65.0), (1.2, 0.0))),
        ("oval", ((2510.0, 4000.0), (0.0, 300.0), (3999.0, 4000.0))),
    ],
)
def test_positions_only_path_equals_full_kinematics(scenario, name, p):
    # The coverage path asks for positions without derivatives; they must be bit-identical to the
    # positions of the full kinematics, for every convention, over several periods (joins included).
    t = torch.cat([torch.arange(0.0, 4000.0, 0.7, dtype=F64), torch.tensor([0.0, 250.0, 500.0, 1000.0], dtype=F64)])
    prm = torch.tensor(p, dtype=F64)
    for opts in _every_convention(name):
        c = make_curve(name, scenario, **opts)
        pos = c.positions(prm, t)
        kin = c.kinematics(prm, t, derivatives=True)
        assert kin.vel is not None and c.kinematics(prm, t).vel is None, opts
        assert pos.shape == (len(p), scenario.N, len(t), 2)
        assert torch.equal(pos, kin.pos), opts
