"""Bounds that certify (uavrl.physics.bounds): the level-flight floor's gap and the static covering bound."""

from __future__ import annotations

import json
import math

import pytest
from scipy.optimize import minimize_scalar

from uavrl.physics import Scenario
from uavrl.physics.bounds import COVER_RTOL, COVERING_RATIO, covering_bound, covering_ratio, floor_gap


def test_known_covering_radii():
    # r_N of N equal disks covering the unit disk: 1, 1, sqrt(3)/2, sqrt(2)/2, 0.609383 (Neville),
    # 0.555905 (Bezdek), 1/2; the brackets must hold the literature's values.
    known = {1: 1.0, 2: 1.0, 3: 0.8660254037844386, 4: 0.7071067811865476, 5: 0.6093828640, 6: 0.5559052114, 7: 0.5}
    for n, r in known.items():
        lo, hi = COVERING_RATIO[n]
        assert lo <= r <= hi and hi - lo <= 1.0001e-6, n
    # beyond the table only the area bound N pi r^2 >= pi is known
    assert covering_ratio(9) == (1.0 / 3.0, None)


@pytest.mark.parametrize(
    "n,status",
    [(1, "impossible"), (2, "impossible"), (3, "impossible"), (4, "possible"), (5, "possible"), (7, "possible")],
)
def test_table1_cell_by_number_of_uavs(n, status):
    # Table 1: R = sqrt(gamma0/gamma - H^2) = 3124.5 m in a 4000 m cell, R/rho = 0.7811: three
    # disks need 0.866 rho, four need 0.707 rho.
    b = covering_bound(Scenario(N=n))
    assert b["coverage_radius_ratio"] == pytest.approx(3124.4795 / 4000.0, rel=1e-7)
    assert b["static_cover"] == status
    assert b["tmax_zero_impossible"] == (status == "impossible")


def test_bound_switches_exactly_at_the_covering_radius():
    # rho chosen so that R / rho sits just below / just above r_4 = sqrt(2)/2 (relative 1e-9).
    s = Scenario(N=4)
    R = s.coverage_radius
    r4 = math.sqrt(2.0) / 2.0
    below = covering_bound(Scenario(N=4, rho=R / (r4 * (1 - 1e-9))))
    above = covering_bound(Scenario(N=4, rho=R / (r4 * (1 + 1e-9))))
    assert below["static_cover"] == "impossible" and below["tmax_zero_impossible"]
    assert above["static_cover"] == "possible" and not above["tmax_zero_impossible"]
    # inside the six-digit bracket of r_5 nothing is claimed
    lo, hi = COVERING_RATIO[5]
    mid = covering_bound(Scenario(N=5, rho=R / (0.5 * (lo + hi))))
    assert mid["static_cover"] == "unknown" and not mid["tmax_zero_impossible"]
    # many UAVs: only the area bound can certify
    assert covering_bound(Scenario(N=20, rho=R * math.sqrt(20) * 1.01))["static_cover"] == "impossible"
    assert covering_bound(Scenario(N=20, rho=R * 2.0))["static_cover"] == "unknown"


@pytest.mark.parametrize("n", [3, 4, 7])
def test_a_cell_exactly_at_the_covering_radius_is_not_called_impossible(n):
    """rho = R / r_N puts R / rho exactly at r_N (N = 4: it computes as 0.7071067811865475, one ulp
    below the table's 0.7071067811865476): N disks of radius r_N do cover the cell, so it must not be
    certified impossible, nor (within the rounding margin COVER_RTOL) claimed possible. Guards
    ``ratio < low`` turned into ``ratio <= low`` and a comparison that rests on the last bit."""
    R = Scenario(N=n).coverage_radius
    r_n = COVERING_RATIO[n][0]
    at = covering_bound(Scenario(N=n, rho=R / r_n))
    assert at["static_cover"] == "unknown" and not at["tmax_zero_impossible"], at["coverage_radius_ratio"]
    # beyond the margin either way the bound decides (relative 1e-9 >> COVER_RTOL = 1e-12)
    assert covering_bound(Scenario(N=n, rho=R / (r_n * (1 - 1e-9))))["static_cover"] == "impossible"
    assert covering_bound(Scenario(N=n, rho=R / (r_n * (1 + 1e-9))))["static_cover"] == "possible"
    # the cell built is at r_N to rounding, well inside the margin
    assert at["coverage_radius_ratio"] == pytest.approx(r_n, rel=0.01 * COVER_RTOL)


def test_floor_gap_against_an_independent_floor():
    s = Scenario()
    floor = minimize_scalar(
        lambda v: s.c1 * v**3 + s.c2 / v, bounds=(1.0, 200.0), method="bounded", options={"xatol": 1e-10}
    ).fun
    assert floor == pytest.approx(99.8396, abs=1e-3)
    g = floor_gap(104.15, s)
    assert g["gap_to_floor_w"] == pytest.approx(104.15 - floor, rel=1e-9)
    assert g["gap_to_floor_pct"] == pytest.approx(100.0 * (104.15 - floor) / floor, rel=1e-9)
    assert floor_gap(99.0, s)["gap_to_floor_w"] < 0  # a reading below the floor shows as such


def test_evaluate_result_states_the_bounds(tmp_path):
    out = tmp_path / "ev"
    from helpers import uavrl

    p = uavrl("evaluate", "scenario.N=3", "coverage.grid_n=11", "coverage.dt=10", f"hydra.run.dir={out}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    r = json.loads((out / "results.jsonl").read_text().splitlines()[0])
    assert r["gap_to_floor_w"] == pytest.approx(r["avg_power_w"] - r["level_flight_min_power_w"], rel=1e-12)
    assert r["gap_to_floor_pct"] == pytest.approx(100 * r["gap_to_floor_w"] / r["level_flight_min_power_w"], rel=1e-12)
    assert r["covering_bound"]["tmax_zero_impossible"] is True
    assert r["tmax_worst_s"] > 0
