"""Numbers the README and docs print from a computed value, recomputed: each sentence is checked
against the physics that gives it, so a wrong digit (or a design rounded the wrong way) fails here."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
import torch

from uavrl.physics import Scenario, evaluate_designs, make_curve
from uavrl.physics.flight import FlightSpec, flight_envelope

ROOT = Path(__file__).resolve().parent.parent


def text(name: str) -> str:
    return " ".join((ROOT / name).read_text().split())  # (sentences wrap across lines)


def test_the_level_flight_optimum_speed_in_physics_md():
    """v* = (c2 / 3 c1)^(1/4) minimises c1 v^3 + c2 / v (Table 1: 30.05 m/s)."""
    s = Scenario()
    v = (s.c2 / (3 * s.c1)) ** 0.25
    assert f"(c2 / 3 c1)^¼ = {v:.2f} m/s" in text("docs/physics.md")


@pytest.mark.parametrize("doc", ["README.md", "docs/results.md", "docs/compare.md"])
def test_the_printed_ring_covers_the_cell_as_printed(doc):
    """The P4 ring is printed as a = b = 3124.479 m at tau = 653.8 s: pasted back it covers the cell
    (T_max = 0) at the quoted 99.9045 W; rounded up to 3124.48 m (above R = 3124.4795 m) it leaves
    the cell's centre uncovered for the whole window. The docs print R to the digits that show it."""
    t = text(doc)
    a = float(re.search(r"a = b (?:= |≈ R \()?(3124\.\d+) m", t).group(1))
    R = Scenario().coverage_radius
    assert f"R = {R:.4f} m" in t and a < R
    curve = make_curve("oval", Scenario())
    ev = evaluate_designs(curve, torch.tensor([[a, a, 653.8], [3124.48, 3124.48, 653.8]], dtype=torch.float64))
    ok, rounded = ev.summary(0), ev.summary(1)
    assert ok["tmax_worst_s"] == 0 and f"{ok['avg_power_w']:.4f}" == "99.9045"
    assert rounded["tmax_worst_s"] == 1000.0


def test_the_schedules_cut_the_spirals_outage_by_what_readme_says():
    """README: 34.2 -> 21.8-24.6 s is a cut of 28-36 % (not a halving): the percentages from the
    table of docs/problems.md."""
    t = text("README.md")
    lo, hi = 21.8, 24.6
    base = 34.2
    assert f"by {round(100 * (base - hi) / base)}–{round(100 * (base - lo) / base)} % ({base} → {lo}–{hi} s" in t
    assert f"by {round(100 * (base - hi) / base)}–{round(100 * (base - lo) / base)} %" in text("docs/problems.md")


def test_the_near_ring_is_within_the_flight_limits_only_at_the_default_step():
    """docs/planning.md: the N = 4 near-ring oval (a = 2400, b = 2420 m, tau = 490 s) reads load
    factor 1.07 at flight.dt = 0.1 s (within 1.1224) and 3.51 at 0.01 s (its corners)."""
    curve = make_curve("oval", dataclasses.replace(Scenario(), N=4))
    p = torch.tensor([[2400.0, 2420.0, 490.0]], dtype=torch.float64)
    coarse, fine = (flight_envelope(curve, p, FlightSpec(dt=dt)) for dt in (0.1, 0.01))
    assert bool(coarse["within"][0]) and not bool(fine["within"][0])
    t = text("docs/planning.md")
    assert f"{float(coarse['load_factor_max'][0]):.2f} at 0.1 s, {float(fine['load_factor_max'][0]):.2f} at 0.01 s" in t


def test_the_demo_output_in_readme_is_what_the_demo_computes():
    """README "Start": `make demo` (the default spiral at grid 41, dt 0.5 s) prints 102.151... W,
    a worst T_max of 201 s and a worst P_c of 0.663, and the sentence under it rounds them."""
    from uavrl.physics import CoverageSpec

    curve = make_curve("spiral", Scenario())
    ev = evaluate_designs(
        curve, torch.tensor([[0.77, 13.4163, 1000.0]], dtype=torch.float64), spec=CoverageSpec(grid_n=41, dt=0.5)
    )
    got = ev.summary(0)
    t = text("README.md")
    assert (
        f'"avg_power_w": {got["avg_power_w"]!r}, "tmax_worst_s": {got["tmax_worst_s"]!r}, '
        f'"coverage_min": {got["coverage_min"]!r}' in t
    )
    assert (
        f"averages {got['avg_power_w']:.1f} W per UAV and leaves some ground point uncovered for "
        f"{got['tmax_worst_s']:g} s at a stretch (P_c = {got['coverage_min']:g} at the worst point"
    ) in t


def test_the_glossarys_radius_and_floor_are_table_1s():
    """README glossary: R = 3124.4795 m and the level-flight floor min_v c1 v^3 + c2/v = 99.84 W."""
    s = Scenario()
    v = (s.c2 / (3 * s.c1)) ** 0.25
    t = text("README.md")
    assert f"({s.coverage_radius:.4f} m in Table 1)" in t
    assert f"min_v c1 v³ + c2/v = {s.c1 * v**3 + s.c2 / v:.2f} W" in t
    assert f"({s.rho:g} m in Table 1)" in t and f"altitude ({s.H:g} m)" in t
