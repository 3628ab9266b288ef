"""The formation family (curve=formation): UAVs circling the cell's centre, in closed form.

Power: eq. (16) for a ring flown |turns| times per tau equals eq. (8) sampled on the true motion (a
steady circle: the same at every instant, so the midpoint rule is exact to rounding). Flight
envelope: speed 2 pi |turns| r / tau, load factor sqrt(1 + (v^2/(r g))^2), radius r. Certificate:
the family's designs are read by the grid-free certificate; the planner's fewest fleet at 0.1 dB
pasted into the family gives the planner's power and certifies."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from uavrl.core.errors import ConfigError
from uavrl.physics import CoverageSpec, Scenario, evaluate_designs, make_curve
from uavrl.physics.certificate import certify
from uavrl.physics.flight import FlightSpec, flight_envelope
from uavrl.physics.formations import circling_power, fewest_uavs

T = dict(dtype=torch.float64)


def design(*rows: list[float]) -> torch.Tensor:
    return torch.tensor(rows, **T)


@pytest.mark.parametrize(
    "r,turns,tau", [(2400.0, 1.0, 500.0), (800.0, -2.0, 300.0), (3900.0, 3.5, 4000.0), (50.0, 0.25, 100.0)]
)
def test_closed_form_power_is_eq8_on_the_motion_and_the_circling_power(r, turns, tau):
    s = Scenario()
    curve = make_curve("formation", s)
    p = design([r, turns, tau])
    closed = float(curve.average_power(p))
    exact = float(curve.average_power(p, "exact", 0.5))
    v = 2 * math.pi * abs(turns) * r / tau
    assert closed == pytest.approx(exact, rel=1e-9)  # the midpoint rule on a constant: rounding only
    assert closed == pytest.approx(float(circling_power(v, r, s)), rel=1e-12)
    assert closed >= s.level_flight_min_power * (1 - 1e-12)


def test_the_flight_envelope_is_the_circles_closed_form():
    s = Scenario()
    curve = make_curve("formation", s)
    p = design([2400.0, 1.0, 500.0], [800.0, -2.0, 300.0], [3900.0, 3.5, 400.0])
    env = flight_envelope(curve, p, FlightSpec())
    r, turns, tau = p.unbind(-1)
    v = 2 * math.pi * turns.abs() * r / tau
    load = torch.sqrt(1 + (v * v / r / s.g) ** 2)
    torch.testing.assert_close(env["speed_min_mps"], v, rtol=1e-9, atol=0)
    torch.testing.assert_close(env["speed_max_mps"], v, rtol=1e-9, atol=0)
    torch.testing.assert_close(env["load_factor_max"], load, rtol=1e-9, atol=0)
    torch.testing.assert_close(env["radius_max_m"], r, rtol=1e-9, atol=0)
    # within: 30.2 m/s at load 1.0003; 33.5 m/s at r = 800 m, n = 1.02; 214 m/s is above v_max
    assert env["within"].tolist() == [True, True, False]


def test_a_formation_that_hovers_is_refused_naming_turns():
    curve = make_curve("formation", Scenario())
    with pytest.raises(ConfigError, match=r"curve.turns=0: a fixed wing cannot hover: allowed 0 < \|turns\| <= 16"):
        curve.check_params(design([2400.0, 0.0, 500.0]))


def test_the_planners_fewest_fleet_pasted_into_the_family_gives_its_power_and_certifies():
    """0.1 dB (R = 3124 m): the planner's fewest fleet (4 UAVs, exact) as a rigid rotation of the
    formation family (per_uav=[r,theta]): the same fleet-mean power, certified, no hole in the maps."""
    s = Scenario()
    answer = fewest_uavs(s)
    f = answer.formation
    assert answer.exact and answer.found == 4 and f is not None and set(f.harmonic.tolist()) == {1}
    s4 = dataclasses.replace(s, N=4)
    curve = make_curve("formation", s4, per_uav=["r", "theta"])
    r = np.hypot(f.centres[:, 0], f.centres[:, 1])
    theta = np.arctan2(f.centres[:, 1], f.centres[:, 0])
    p = design([*r, 1.0, *theta, f.tau_s])
    assert float(curve.average_power(p)) == pytest.approx(f.power_w, rel=1e-12)
    cert = certify(curve, p)
    assert cert is not None and cert.covered and cert.slack_m == pytest.approx(f.slack_m, abs=1e-6)
    ev = evaluate_designs(curve, p, spec=CoverageSpec(grid_n=41, dt=1.0))
    assert float(ev.summary(0)["tmax_worst_s"]) == 0.0


def test_rings_at_their_own_speeds_are_certified_by_bands():
    """per_uav=[r,turns,theta]: an inner ring of 3 UAVs at 2 laps and an outer ring of 6 at 1 lap are
    two speeds: the certificate reads their bands (or the core rotation), never a rigid rotation."""
    s = dataclasses.replace(Scenario(), N=9, gamma_db=3.0)
    curve = make_curve("formation", s, per_uav=["r", "turns", "theta"])
    r = [1000.0] * 3 + [3000.0] * 6
    turns = [2.0] * 3 + [1.0] * 6
    theta = [2 * math.pi * i / 3 for i in range(3)] + [2 * math.pi * i / 6 for i in range(6)]
    cert = certify(curve, design([*r, *turns, *theta, 600.0]))
    assert cert is not None and cert.kind != "rigid rotation"


def test_rings_repeat_every_tau_over_the_gcd_of_their_turns_and_need_whole_turns():
    s = dataclasses.replace(Scenario(), N=3)
    curve = make_curve("formation", s, per_uav=["r", "turns", "theta"])
    p = design([1000.0, 2000.0, 3000.0, 2.0, 4.0, -6.0, 0.0, 1.0, 2.0, 600.0])
    assert float(curve.period(p)) == pytest.approx(300.0, rel=1e-15)  # gcd(2, 4, 6) = 2
    assert float(make_curve("formation", s).period(design([1000.0, -2.5, 600.0]))) == pytest.approx(240.0)
    half = design([1000.0, 2000.0, 3000.0, 2.0, 1.5, 1.0, 0.0, 1.0, 2.0, 600.0])
    assert curve.feasible(torch.cat([p, half])).tolist() == [True, False]
    with pytest.raises(
        ConfigError,
        match=r"curve.turns of each UAV = \[2, 1.5, 1\]: with curve.per_uav=\[turns\] "
        "allowed whole numbers",
    ):
        curve.check_params(half)


def _within(curve, p: torch.Tensor, spec: FlightSpec) -> bool:
    return bool(flight_envelope(curve, p, spec)["within"][0])


@pytest.mark.parametrize(
    "per_uav,row",
    [
        ((), [2400.0, 1.0, 500.0]),  # one ring: the speed limit binds at both ends
        ((), [300.0, -2.0, 90.0]),  # a small ring: the load factor binds before v_max
        # two rings at their own speeds: the inner one (200 m, 3 laps) decides the shortest tau
        (("r", "turns", "theta"), [200.0, 3000.0, 3000.0, 3.0, 1.0, 1.0, 0.0, 1.0, 3.0, 700.0]),
    ],
)
def test_the_closed_form_tau_range_is_where_the_sampled_envelope_says_within(per_uav, row):
    """``Formation.tau_within_limits`` (v_i = 2 pi |turns_i| r_i / tau against v_min, v_max and the load
    factor) against the flight envelope read on the motion: within at both ends (a hair inside: the ends
    are exact up to rounding), outside 0.1 % beyond either. A slip in the load factor's cap or in which
    UAV decides an end moves an end by far more than 0.1 %."""
    s = dataclasses.replace(Scenario(), N=3)
    curve = make_curve("formation", s, per_uav=list(per_uav))
    spec = FlightSpec()
    p = design(row)
    lo, hi = curve.tau_within_limits(p, spec.v_min, spec.v_max, spec.load_max)
    assert 0 < lo < hi

    def at(tau: float) -> torch.Tensor:
        q = p.clone()
        q[0, -1] = tau
        return q

    assert _within(curve, at(lo * (1 + 1e-9)), spec) and _within(curve, at(hi * (1 - 1e-9)), spec)
    assert not _within(curve, at(lo * 0.999), spec) and not _within(curve, at(hi * 1.001), spec)


def test_evaluate_refuses_a_formation_outside_the_limits_with_enforce_and_names_the_taus_that_fit(tmp_path):
    """flight.enforce=true: a design outside the limits is bad input (one line, exit 2, nothing written),
    naming its speed and load factor and, for a formation, the curve.tau range; both printed ends
    pasted back are evaluated (they are rounded inwards)."""
    import re

    from helpers import refused, uavrl

    out = tmp_path / "run"
    args = ["curve=formation", "curve.tau=10", "flight.enforce=true", f"hydra.run.dir={out}", "max_plots=0"]
    line = refused(uavrl("evaluate", *args, cwd=tmp_path), "evaluate", "curve.tau=10: the design flies outside")
    assert "speed 1508-1508 m/s (allowed 3-100 m/s)" in line and "load factor up to 96.588" in line
    assert not out.exists()
    lo, hi = map(float, re.search(r"allowed curve.tau in \[([\d.]+), ([\d.]+)\]", line).groups())
    # 2 pi 2400 m / 100 m/s = 150.796 s (rounded up); 2 pi 2400 m / 3 m/s = 5026.55 s (rounded down)
    assert (lo, hi) == (150.8, 5026.5)
    for tau in (lo, hi):
        run = tmp_path / f"tau{tau:g}"
        p = uavrl(
            "evaluate",
            *args[:1],
            f"curve.tau={tau:g}",
            *args[2:3],
            f"hydra.run.dir={run}",
            "max_plots=0",
            "coverage.grid_n=11",
            "coverage.dt=10",
            cwd=tmp_path,
        )
        assert p.returncode == 0, p.stderr[-2000:]
        assert '"within_limits": true' in (run / "results.jsonl").read_text()
    # another family: the values and the limits, no tau range (not in closed form); enforce=false reports it
    spiral = ["curve=spiral", "curve.tau=100", "coverage.grid_n=11", "coverage.dt=10", "max_plots=0"]
    line = refused(uavrl("evaluate", *spiral, "flight.enforce=true", f"hydra.run.dir={out}", cwd=tmp_path), "evaluate")
    assert "allowed a design within them, or flight.enforce=false" in line and not out.exists()
    assert uavrl("evaluate", *spiral, "flight.enforce=false", f"hydra.run.dir={out}", cwd=tmp_path).returncode == 0
