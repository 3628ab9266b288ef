"""The grid-free certificate of worst T_max = 0 (uavrl.physics.certificate) against known covering
radii, a dense sampling of the cell and the coverage maps of formations flown by curve=fourier."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from uavrl.physics import Scenario, make_curve
from uavrl.physics.certificate import (
    CERT_MARGIN_M,
    certify,
    core_cover,
    covering_radius,
    ring_band,
    rings_cover,
    static_cover,
)
from uavrl.physics.coverage import outage_maps, user_grid

F64 = torch.float64
RHO = 4000.0
TAU = 1000.0


def hexagonal(rho: float = RHO) -> np.ndarray:
    """Seven UAVs: one at the centre, six at sqrt(3)/2 rho: the optimal cover, r_7 = rho/2."""
    ring = [
        (math.sqrt(3) / 2 * rho * math.cos(k * math.pi / 3), math.sqrt(3) / 2 * rho * math.sin(k * math.pi / 3))
        for k in range(6)
    ]
    return np.array([(0.0, 0.0), *ring])


def regular(n: int, radius: float, phase: float = 0.0) -> np.ndarray:
    return np.array(
        [
            (radius * math.cos(phase + 2 * math.pi * j / n), radius * math.sin(phase + 2 * math.pi * j / n))
            for j in range(n)
        ]
    )


def test_known_covering_radii_are_reproduced():
    """r_3 = sqrt(3)/2 (three UAVs at rho/2), r_4 = sqrt(2)/2 (four at rho/sqrt(2)), r_7 = 1/2 (the
    hexagonal seven) to float64 rounding (1e-12 relative: a few operations on numbers of order rho);
    one UAV at the centre needs rho, one at x needs rho + |x| (the antipodal rim point)."""
    cases = [
        (regular(3, RHO / 2), math.sqrt(3) / 2),
        (regular(4, RHO / math.sqrt(2)), math.sqrt(2) / 2),
        (hexagonal(), 0.5),
    ]
    for centres, r in cases:
        need, _ = covering_radius(centres, RHO)
        assert need == pytest.approx(r * RHO, rel=1e-12)
    assert covering_radius(np.zeros((1, 2)), RHO)[0] == pytest.approx(RHO, rel=1e-15)
    need, far = covering_radius(np.array([[700.0, 0.0]]), RHO)
    assert need == pytest.approx(RHO + 700.0, rel=1e-15) and far == pytest.approx((-RHO, 0.0), abs=1e-9)


@pytest.mark.parametrize("seed", range(40))
def test_the_covering_radius_bounds_a_dense_sampling_of_the_cell(seed):
    """Against a polar sampling of the cell (radial step 20 m, at most 20 m between neighbours on a
    circle, the rim included): the distance to the nearest UAV is 1-Lipschitz, so the exact maximum
    lies between the samples' maximum and that plus the farthest any point is from a sample
    (sqrt(10^2 + 10^2) = 14.2 m). Guards every candidate kind (a dropped circumcentre, bisector-rim
    crossing or antipodal rim point reads hundreds of metres below the samples)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 13))
    r = RHO * rng.uniform(0.0, 1.1) * np.sqrt(rng.uniform(0, 1, n))
    a = rng.uniform(0, 2 * math.pi, n)
    centres = np.stack((r * np.cos(a), r * np.sin(a)), -1)
    need, witness = covering_radius(centres, RHO)
    radii = np.linspace(0.0, RHO, 201)
    pts = [np.zeros((1, 2))]
    for s in radii[1:]:
        m = int(math.ceil(2 * math.pi * s / 20.0))
        th = np.arange(m) * 2 * math.pi / m
        pts.append(np.stack((s * np.cos(th), s * np.sin(th)), -1))
    p = np.concatenate(pts)
    sampled = np.sqrt(((p[:, None, :] - centres[None]) ** 2).sum(-1)).min(-1).max()
    assert sampled - 1e-9 <= need <= sampled + math.hypot(10.0, 10.0)
    assert math.hypot(*witness) <= RHO * (1 + 1e-12)
    assert np.sqrt(((np.array(witness) - centres) ** 2).sum(-1)).min() == pytest.approx(need, rel=1e-12)


def formation(n: int, xy: np.ndarray, harmonic=1, sign=1, harmonics: int = 1, **scenario):
    curve = make_curve("fourier", Scenario(N=n, **scenario), harmonics=harmonics)
    return curve, curve.circling_design(torch.as_tensor(xy, dtype=F64), harmonic, sign, tau=TAU)


def tmax_at(curve, design, points: np.ndarray, radius: float, dt: float = TAU / 360) -> np.ndarray:
    """Worst outage in s at ``points`` (m) over one period sampled every ``dt`` s from t = 0 (the
    native maps, exact at the samples)."""
    t = torch.arange(int(round(TAU / dt)), dtype=F64) * dt
    xy = curve.positions(design, t)
    _, tmax = outage_maps(xy, torch.as_tensor(points, dtype=F64), radius * radius, dt, wrap=True)
    return tmax[0].numpy()


def test_the_certificate_and_the_maps_never_disagree_on_200_random_formations():
    """Rigid rotations of 4-9 UAVs placed at random or as shaken rings: certified (slack >= 1 mm) => T_max = 0 at the
    21 x 21 grid, at 20 random off-grid points and at the witness; failing by more than a metre =>
    the witness (the cell's point farthest from every UAV at t = 0, a sample) is in outage. Both
    kinds occur often enough to mean something."""
    rng = np.random.default_rng(2026)
    s = Scenario()
    R = s.coverage_radius
    grid, _ = user_grid(RHO, 21)
    counts = {"certified": 0, "broken": 0}
    for _ in range(200):
        n = int(rng.integers(4, 10))
        if rng.uniform() < 0.5:  # anywhere in the cell
            r = RHO * rng.uniform(0.2, 0.95) * np.sqrt(rng.uniform(0, 1, n))
            a = rng.uniform(0, 2 * math.pi, n)
            xy = np.stack((r * np.cos(a), r * np.sin(a)), -1)
        else:  # a ring of n (or a centre UAV and a ring of n - 1) shaken by up to 500 m
            k = n - int(rng.integers(0, 2))
            xy = np.concatenate((np.zeros((n - k, 2)), regular(k, RHO * rng.uniform(0.45, 0.8), rng.uniform(0, 6.3))))
            xy = xy + rng.normal(0.0, rng.uniform(0.0, 500.0), (n, 2)) + [[1.0, 0.0]]  # no UAV exactly at rest
        curve, design = formation(n, xy, sign=int(rng.choice([-1, 1])))
        cert = certify(curve, design)
        assert cert is not None and cert.kind == "rigid rotation"
        off = rng.uniform(-RHO, RHO, (60, 2))
        off = off[np.hypot(off[:, 0], off[:, 1]) <= RHO][:20]
        pts = np.concatenate((grid.numpy(), off, np.array([cert.witness])))
        tmax = tmax_at(curve, design, pts, R)
        if cert.covered:
            counts["certified"] += 1
            assert (tmax == 0).all()
        elif cert.slack_m < -1.0:
            counts["broken"] += 1
            assert tmax[-1] > 0
    assert counts["certified"] >= 20 and counts["broken"] >= 20, counts


@pytest.mark.parametrize("dt", [1.0, 0.37, 5.0])
def test_a_certified_formation_has_no_outage_at_any_resolution(dt):
    """The hexagonal seven needs rho/2 = 2000 m (R = 3124.5 m: 1124.5 m of slack): T_max = 0 at every
    point of grids of 11-41 points a side and at off-grid points, whatever the sampling step."""
    xy = hexagonal() + [[1.0, 0.0]] * np.eye(7)[:, :1]  # the centre UAV circles at 1 m (no UAV at rest)
    curve, design = formation(7, xy, sign=-1)
    cert = certify(curve, design)
    R = Scenario().coverage_radius
    assert cert.covered and R - 2001.0 <= cert.slack_m <= R - 2000.0
    rng = np.random.default_rng(7)
    for n in (11, 24, 41):
        grid, _ = user_grid(RHO, n)
        off = rng.uniform(-RHO / math.sqrt(2), RHO / math.sqrt(2), (50, 2))
        pts = np.concatenate((grid.numpy(), off))
        assert (tmax_at(curve, design, pts, R, dt) == 0).all()


def test_shrinking_the_radius_by_the_slack_and_a_metre_opens_a_hole():
    """The certificate's slack is the whole margin: with R less slack + 1 m the cover fails and the
    maps show the witness in outage; with R less slack - 1 m it still holds."""
    rng = np.random.default_rng(3)
    xy = regular(6, 2600.0, 0.3) + rng.normal(0.0, 40.0, (6, 2))
    curve, design = formation(6, xy)
    R = Scenario().coverage_radius
    cert = certify(curve, design)
    assert cert.covered
    tight = R - cert.slack_m
    worse, better = static_cover(xy, tight - 1.0, RHO), static_cover(xy, tight + 1.0, RHO)
    assert not worse.covered and worse.slack_m == pytest.approx(-1.0, abs=1e-6)
    assert better.covered and better.slack_m == pytest.approx(1.0, abs=1e-6)
    # within the margin nothing is certified: half a millimetre short or half a millimetre spare
    assert not static_cover(xy, tight - 0.5 * CERT_MARGIN_M, RHO).covered
    assert not static_cover(xy, tight + 0.5 * CERT_MARGIN_M, RHO).covered
    assert static_cover(xy, tight + 2 * CERT_MARGIN_M, RHO).covered
    grid, _ = user_grid(RHO, 21)
    pts = np.concatenate((grid.numpy(), np.array([worse.witness])))
    assert tmax_at(curve, design, pts, tight - 1.0)[-1] > 0
    assert (tmax_at(curve, design, pts, tight + 1.0) == 0).all()


@pytest.mark.parametrize("n", [1, 2, 3, 5, 12])
def test_a_rings_band_is_the_radii_it_covers_at_every_angle(n):
    """Inside [s_lo, s_hi] every point of the circle of radius s is within R of one of the n UAVs
    (checked on 720 angles and 50 radii); 1 m outside it the point midway between two UAVs is not."""
    r, R = {1: 1000.0, 2: 1500.0, 3: 1900.0}.get(n, 2500.0), 1800.0  # each with r sin(pi/n) < R
    lo, hi = ring_band(n, r, R)
    uav = regular(n, r)
    for s in np.linspace(max(lo, 0.0), hi, 50):
        th = np.linspace(0, 2 * math.pi, 720, endpoint=False)
        p = np.stack((s * np.cos(th), s * np.sin(th)), -1)
        assert (np.sqrt(((p[:, None] - uav[None]) ** 2).sum(-1)).min(-1) <= R * (1 + 1e-12)).all()
    mid = math.pi / n  # the worst angle, midway between UAV 0 and UAV 1
    for s in (lo - 1.0, hi + 1.0):
        if s >= 0:
            p = np.array([s * math.cos(mid), s * math.sin(mid)])
            assert np.sqrt(((p - uav) ** 2).sum(-1)).min() > R
    assert ring_band(12, 4000.0, 500.0) is None  # twelve 500 m disks cannot close a 4 km circle
    assert ring_band(1, 2500.0, 1800.0) is None  # one UAV 2.5 km out covers no circle at every angle


def test_rings_at_their_own_speeds_are_certified_only_when_their_bands_cover_the_cell():
    """A centre ring of one and a ring of six at another speed and direction: certified (bands
    overlap, slack = the narrowest depth) and T_max = 0 in the maps over the period with off-grid
    points; pushed outwards until the bands part, not certified."""
    R = Scenario().coverage_radius
    xy = np.concatenate((regular(1, 300.0), regular(6, 3400.0, 0.2)))
    curve, design = formation(7, xy, harmonic=[3, 1, 1, 1, 1, 1, 1], sign=[-1, 1, 1, 1, 1, 1, 1], harmonics=3)
    cert = certify(curve, design)
    assert cert.kind == "rings" and cert.covered and len(cert.bands) == 2
    (l0, h0), (l1, h1) = sorted(cert.bands)
    assert h0 == pytest.approx(R - 300.0, rel=1e-12) and l1 < h0
    assert cert.slack_m == pytest.approx(min(0.5 * (h0 - l1), h1 - RHO), rel=1e-9)
    grid, _ = user_grid(RHO, 31)
    off = np.random.default_rng(5).uniform(-RHO / math.sqrt(2), RHO / math.sqrt(2), (100, 2))
    assert (tmax_at(curve, design, np.concatenate((grid.numpy(), off)), R, dt=0.5) == 0).all()
    apart = rings_cover([(1, 2500.0), (6, 3900.0)], R, RHO)  # bands [0, 624] and [936, ...] m
    assert not apart.covered and apart.slack_m < -CERT_MARGIN_M
    # one UAV circling at 100 m covers [0, R - 100]: the slack is R - 100 - rho, certified past the margin only
    for spare, covered in ((-0.5, False), (0.5, False), (2.0, True)):
        one = rings_cover([(1, 100.0)], RHO + 100.0 + spare * CERT_MARGIN_M, RHO)
        assert one.covered == covered and one.slack_m == pytest.approx(spare * CERT_MARGIN_M, abs=1e-9)


def test_only_circling_designs_get_a_certificate_and_on_shared_channels_only_rigid_ones():
    """A design whose UAVs do not all circle the centre, or UAVs of several speeds that are no
    regular rings, or UAVs at several speeds on shared channels (their SINR map changes as they
    turn): no certificate."""
    curve, design = formation(5, regular(5, 2500.0))
    xy, m, sign = curve.circling(design)
    assert torch.allclose(xy, torch.as_tensor(regular(5, 2500.0), dtype=F64), atol=1e-9) and (m == 1).all()
    moved = design.clone()
    moved[0, 0] = 10.0  # UAV 1's centre off the cell's centre
    assert certify(curve, moved) is None
    uneven = formation(5, regular(5, 2500.0), harmonic=[1, 1, 1, 1, 1], sign=[1, 1, 1, -1, -1])
    cert = certify(*uneven)  # three and two of one radius at two speeds: no regular rings, and the two
    assert cert.kind == "rigid rotation with inner circles" and not cert.covered  # as inner circles fail
    # shared channels: a rigid rotation gets the SINR bound (uavrl.physics.certificate.sinr_static_cover,
    # tests/test_sinr_certificate.py); here it fails with a hole at its witness; two speeds get none
    shared, d = formation(5, regular(5, 2500.0), channels=(0, 0, 1, 1, 2))
    cert = certify(shared, d)
    assert cert.kind == "rigid rotation, SINR" and not cert.covered and cert.slack_db < 0
    two = formation(5, regular(5, 2500.0), harmonic=[1, 1, 1, 1, 1], sign=[1, 1, 1, -1, -1], channels=(0, 0, 1, 1, 2))
    assert certify(*two) is None


def test_every_design_summary_states_its_certificate():
    """The docs' example (docs/physics.md): Table 1, five UAVs on one ring of 2200 m with tau = 460 s
    (curve=fourier, K = 1): certified with covering radius 2569.30 m (the rim point midway between two
    UAVs: sqrt(rho^2 + r^2 - 2 rho r cos 36 deg)), slack R - 2569.30 = 555.18 m, 99.97 W; a spiral
    design has no certificate (null)."""
    from uavrl.physics import CoverageSpec, evaluate_designs

    curve, design = formation(5, regular(5, 2200.0))
    design[0, -1] = 460.0
    ev = evaluate_designs(curve, design, spec=CoverageSpec(grid_n=21, dt=1.0))
    row = ev.summary(0)
    cert = row["cover_certificate"]
    rim = math.sqrt(RHO**2 + 2200.0**2 - 2 * RHO * 2200.0 * math.cos(math.pi / 5))
    assert cert["status"] == "certified_feasible" and cert["kind"] == "rigid rotation"
    assert cert["needed_radius_m"] == pytest.approx(rim, rel=1e-12) == pytest.approx(2569.30, abs=0.005)
    assert cert["slack_m"] == pytest.approx(row["coverage_radius_m"] - rim, rel=1e-12)
    assert round(cert["slack_m"], 1) == 555.2 and round(row["avg_power_w"], 2) == 99.97
    assert row["tmax_worst_s"] == 0.0 and row["flight"]["within_limits"]
    spiral = make_curve("spiral", Scenario())
    assert (
        evaluate_designs(spiral, spiral.default_design(), spec=CoverageSpec(grid_n=11, dt=5.0)).summary(0)[
            "cover_certificate"
        ]
        is None
    )


def test_inner_circles_at_their_own_speed_keep_a_rigid_cover():
    """The hexagonal seven with its centre UAV flying its own circle of 150 m three times as fast,
    the other way: the six with a UAV *at* the centre need rho/2 = 2000 m, so the slack is
    R - 2000 - 150 m; certified, and T_max = 0 in the maps at grid and off-grid points. With an inner
    circle wider than the slack, not certified."""
    R = Scenario().coverage_radius
    xy = hexagonal() + [[150.0, 0.0]] * np.eye(7)[:, :1]
    curve, design = formation(7, xy, harmonic=[3, 1, 1, 1, 1, 1, 1], sign=[-1, 1, 1, 1, 1, 1, 1], harmonics=3)
    core = core_cover(hexagonal()[1:], np.array([150.0]), R, RHO)
    assert core.covered and core.slack_m == pytest.approx(R - 2000.0 - 150.0, rel=1e-9)
    cert = certify(curve, design)  # the better of this and the rings' bands (here regular: the bands win)
    assert cert.covered and cert.slack_m >= core.slack_m
    shaken = xy + np.concatenate(([[0.0, 0.0]], np.random.default_rng(1).normal(0, 30.0, (6, 2))))
    irregular = certify(*formation(7, shaken, harmonic=[3, 1, 1, 1, 1, 1, 1], sign=[-1, 1, 1, 1, 1, 1, 1], harmonics=3))
    assert irregular.kind == "rigid rotation with inner circles" and irregular.covered
    grid, _ = user_grid(RHO, 31)
    off = np.random.default_rng(11).uniform(-RHO / math.sqrt(2), RHO / math.sqrt(2), (100, 2))
    assert (tmax_at(curve, design, np.concatenate((grid.numpy(), off)), R, dt=0.5) == 0).all()
    wide = core_cover(hexagonal()[1:], np.array([R - 2000.0 + 1.0]), R, RHO)
    assert not wide.covered and wide.slack_m == pytest.approx(-1.0, abs=1e-6)
