"""Bounds that certify: what no design of any family can beat.

* **Power**: no closed flight averages less than the level-flight floor min_v (c1 v^3 + c2 / v)
  (:attr:`Scenario.level_flight_min_power`, 99.84 W with Table 1): eq. (8)'s bending term is never
  negative and m A.V integrates to zero over a closed cycle. Every power result states its gap to it.
* **Outage**: at every instant the N UAVs are N disks of the coverage radius R on the ground. If no
  placement of N disks of radius R covers the cell (radius rho), some point of the cell is in outage at
  every instant, so **no design of any family reaches worst T_max = 0 over the cell**: a certified
  fact, not a search failure. The smallest radius r_N rho with which N equal disks cover a disk of
  radius rho is known for N = 1..7 (:data:`COVERING_RATIO`); for any N the area gives
  r_N >= 1/sqrt(N). On a finite grid of ground points the uncovered point of an instant may fall
  between grid points, so a grid's worst T_max may still read 0: the bound is stated for the cell.
"""

from __future__ import annotations

import math
from typing import Any

from uavrl.physics.scenario import Scenario

COVERING_RATIO: dict[int, tuple[float, float]] = {
    1: (1.0, 1.0),
    2: (1.0, 1.0),  # two disks need the cell's own radius
    3: (math.sqrt(3.0) / 2.0, math.sqrt(3.0) / 2.0),
    4: (math.sqrt(2.0) / 2.0, math.sqrt(2.0) / 2.0),
    5: (0.609382, 0.609383),  # Neville (1915); Bezdek (1979)
    6: (0.555905, 0.555906),  # Bezdek (1979)
    7: (0.5, 0.5),  # the hexagonal placement
}
"""N -> (lower, upper) bracket of r_N, the least radius (as a fraction of the cell's) of N equal disks
that cover a disk: exact values for N = 1..4 and 7, six-digit brackets for N = 5, 6."""


COVER_RTOL = 1e-12
"""Relative margin by which R / rho must miss a covering radius before a bound claims anything: the
ratio is computed through a square root and two divisions (a few ulps, about 1e-15 relative), so a cell
built to sit exactly at r_N (rho = R / r_N) may read a bit below or above it. Claims are made only
past this margin, in the safe direction ("impossible" needs R / rho < r_N (1 - COVER_RTOL), "possible"
R / rho >= r_N (1 + COVER_RTOL)); within it the status is "unknown". 1e-12 of a 4 km cell is 4 nm."""


def covering_ratio(n: int) -> tuple[float, float | None]:
    """(lower, upper) bounds on r_N for ``n`` >= 1 UAVs: :data:`COVERING_RATIO` where known, else
    the area bound 1/sqrt(n) below and no upper bound (None)."""
    if n < 1:
        raise ValueError(f"covering_ratio needs n >= 1, got {n}")
    if n in COVERING_RATIO:
        return COVERING_RATIO[n]
    return 1.0 / math.sqrt(n), None


def covering_bound(scenario: Scenario) -> dict[str, Any]:
    """Whether N disks of the coverage radius R can cover the cell at all.

    Returns ``{"uavs", "coverage_radius_ratio" (R / rho), "covering_ratio_low", "covering_ratio_high"
    (bounds on r_N; high None where unknown), "static_cover": "impossible" | "possible" | "unknown",
    "tmax_zero_impossible" (certified: no design reaches worst T_max = 0 over the cell),
    "statement"}``."""
    n, ratio = scenario.N, scenario.coverage_radius / scenario.rho
    low, high = covering_ratio(n)
    if ratio < low * (1.0 - COVER_RTOL):
        status = "impossible"
        text = (
            f"{n} disks of radius R = {scenario.coverage_radius:.0f} m ({ratio:.4f} rho) cannot cover the "
            f"cell (they need >= {low:.6f} rho): no design of any family reaches worst T_max = 0 over the cell"
        )
    elif high is not None and ratio >= high * (1.0 + COVER_RTOL):
        status = "possible"
        text = (
            f"{n} disks of radius R = {scenario.coverage_radius:.0f} m ({ratio:.4f} rho) can cover the cell "
            f"(they need {high:.6f} rho): the static bound does not exclude worst T_max = 0"
        )
    else:
        status = "unknown"
        text = (
            f"whether {n} disks of radius {ratio:.4f} rho cover the cell is not decided by the known "
            f"covering radii (r_N >= {low:.6f} rho)"
        )
    return {
        "uavs": n,
        "coverage_radius_ratio": ratio,
        "covering_ratio_low": low,
        "covering_ratio_high": high,
        "static_cover": status,
        "tmax_zero_impossible": status == "impossible",
        "statement": text,
    }


def floor_gap(power_w: float, scenario: Scenario) -> dict[str, float]:
    """An average power's gap to the level-flight floor: ``{"gap_to_floor_w" (W), "gap_to_floor_pct"
    (% of the floor)}`` (negative only for readings that are not closed flights; docs/conventions.md)."""
    floor = scenario.level_flight_min_power
    return {"gap_to_floor_w": power_w - floor, "gap_to_floor_pct": 100.0 * (power_w - floor) / floor}
