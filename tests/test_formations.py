"""Formations (uavrl.physics.formations): the closed-form power of UAVs circling the centre, the
common period of least power, and covers searched by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from uavrl.physics import Scenario, make_curve
from uavrl.physics.bounds import COVERING_RATIO
from uavrl.physics.certificate import covering_radius
from uavrl.physics.formations import best_period, circling_power, least_cover, shipped_cover

F64 = torch.float64


def test_the_closed_form_is_eq8_on_the_formation_itself():
    """UAVs on circles of 300-3900 m at harmonics 1-3 (curve=fourier, K = 3): the family's numeric
    eq. (8) over one period (its exact derivatives, midpoint rule) equals the mean of
    c1 v^3 + c2/v (1 + v^4/(g^2 r^2)) with v = 2 pi m r / tau to 1e-9 (a constant integrand: the
    midpoint rule is exact, the rest is rounding). Guards a slip in the bending term (v^4, g^2, r^2)."""
    s = Scenario()
    c = make_curve("fourier", s, harmonics=3)
    radii = np.array([300.0, 1200.0, 2100.0, 3000.0, 3900.0])
    th = 2 * math.pi * np.arange(5) / 5
    xy = np.stack((radii * np.cos(th), radii * np.sin(th)), -1)
    m = np.array([1, 2, 3, 1, 2])
    d = c.circling_design(torch.as_tensor(xy, dtype=F64), m.tolist(), [1, -1, 1, -1, 1], tau=700.0)
    numeric = float(c.average_power(d, dt=1.0))
    v = 2 * math.pi * m * radii / 700.0
    assert numeric == pytest.approx(float(circling_power(v, radii, s).mean()), rel=1e-9)
    # by hand for one UAV: 1200 m at 2 laps per 700 s
    v1 = 2 * math.pi * 2 * 1200.0 / 700.0
    assert circling_power(v1, 1200.0, s) == pytest.approx(
        s.c1 * v1**3 + s.c2 / v1 * (1 + (v1 * v1 / 1200.0 / s.g) ** 2), rel=1e-14)


def test_the_best_period_is_the_least_mean_power_within_the_limits():
    """Against a scan of 20 000 periods: the period found is no worse than any scanned one that keeps
    every UAV within the limits, and its speeds and load factor are within them. A single ring at
    2200 m needs the level-flight speed (c2 / 3 c1)^(1/4) = 30.05 m/s, tau = 2 pi 2200 / 30.05 s."""
    s = Scenario()
    radii = np.array([150.0, 1400.0, 1400.0, 3100.0, 3100.0, 3100.0])
    p = best_period(radii, s, 3.0, 100.0, 1.1224)
    assert p.within and 3.0 - 1e-9 <= p.speed_min_mps and p.speed_max_mps <= 100.0 + 1e-9
    assert p.load_factor_max <= 1.1224 + 1e-9
    taus = np.geomspace(10.0, 1e5, 20_000)
    w = 2 * math.pi / taus
    v = w[:, None] * radii[None, :]
    ok = ((v >= 3.0) & (v <= 100.0) & (np.sqrt(1 + (w[:, None] ** 2 * radii / s.g) ** 2) <= 1.1224)).all(-1)
    scan = circling_power(v, radii[None, :], s).mean(-1)[ok]
    assert p.power_w <= scan.min() * (1 + 1e-9)
    one = best_period(np.array([2200.0]), s)
    v_star = (s.c2 / (3 * s.c1)) ** 0.25
    # the circle's bending term moves the optimum off v* by about a part in 1e3 at 2.2 km
    assert 2 * math.pi * 2200.0 / one.tau_s == pytest.approx(v_star, rel=2e-3)
    assert one.power_w == pytest.approx(float(circling_power(2 * math.pi * 2200.0 / one.tau_s, 2200.0, s)), rel=1e-12)


def test_a_formation_that_no_common_speed_keeps_within_the_limits_says_so():
    """A UAV at 10 m and one at 3900 m: any common w gives one of them a speed outside [3, 100] m/s
    (3 m/s at 10 m needs w = 0.3 rad/s, i.e. 1170 m/s at 3900 m): within is False."""
    p = best_period(np.array([10.0, 3900.0]), Scenario(), 3.0, 100.0, 1.1224)
    assert not p.within and math.isfinite(p.power_w)


@pytest.mark.parametrize("n", [3, 4, 7])
def test_the_search_finds_the_proven_covers(n):
    """For N = 3, 4, 7 the least covering radius is proven (sqrt(3)/2, sqrt(2)/2, 1/2): the search
    reaches it within 0.2 % and never below it (the exact covering radius of what it returns)."""
    cover = least_cover(n, starts=4)
    low = COVERING_RATIO[n][0]
    assert low * (1 - 1e-12) <= cover.ratio <= low * 1.002
    assert covering_radius(cover.centres, 1.0)[0] == pytest.approx(cover.ratio, rel=1e-15)


def test_every_shipped_cover_is_measured_not_read():
    """uavrl/data/covers.json: each entry's covering radius recomputed exactly is what the file says
    (to 1e-9: float64 centres written as decimals), never below a proven r_N (N <= 7) or the area bound
    1/sqrt(N), every centre inside the cell."""
    import json
    from importlib import resources

    data = json.loads(resources.files("uavrl.data").joinpath("covers.json").read_text())["covers"]
    assert set(map(int, data)) >= set(range(1, 31))
    for key, entry in data.items():
        n = int(key)
        cover = shipped_cover(n, 4000.0)
        assert cover is not None and cover.ratio == pytest.approx(entry["ratio"], rel=1e-9)
        assert cover.ratio >= max(COVERING_RATIO.get(n, (0.0,))[0], 1 / math.sqrt(n)) * (1 - 1e-12)
        assert (np.hypot(cover.centres[:, 0], cover.centres[:, 1]) <= 4000.0 * (1 + 1e-12)).all()
