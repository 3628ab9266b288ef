"""Two concentric rings at their own speeds (uavrl.physics.formations.ring_designs, pareto.method=rings):
the construction, its printed circles, its refusals, and the planner's rings family end to end."""

from __future__ import annotations

import json
import math
import shlex
import subprocess
import sys

import numpy as np
import pytest
import torch

from uavrl.core.errors import ConfigError
from uavrl.physics import formations
from uavrl.physics.formations import (
    RING_INNER,
    RING_INNER_RADII,
    RING_LAPS,
    RING_OUTER_RADII,
    RING_SPEEDS_MPS,
    circles_command,
    ring_designs,
)

RHO = 4000.0


def test_ring_designs_are_two_equally_spaced_rings_of_the_whole_fleet():
    """N = 5: every row is k UAVs on the inner ring (k in 1..3) and 5 - k on the outer, each ring
    equally spaced (the outer midway in its spacing), the inner at its laps per outer lap, the outer
    once per tau at one of the listed speeds; every combination once."""
    n = 5
    d = ring_designs(n, RHO)
    combos = len(RING_INNER) * len(RING_INNER_RADII) * len(RING_OUTER_RADII) * len(RING_LAPS) * len(RING_SPEEDS_MPS)
    assert d.shape == (combos, 3 * n + 1) == (1080, 16)
    seen = set()
    for row in d:
        r, turns, theta, tau = row[:n], row[n : 2 * n], row[2 * n : 3 * n], row[-1]
        k = int(np.sum(r == r.min()))
        assert k in RING_INNER and r[k:].min() == r[k:].max() > r[:k].max()
        assert r[0] / RHO in RING_INNER_RADII and r[-1] / RHO in RING_OUTER_RADII
        assert np.all(turns[:k] == turns[0]) and turns[0] in RING_LAPS and np.all(turns[k:] == 1.0)
        v = 2 * math.pi * r[-1] / tau  # the outer ring's speed, m/s
        assert min(abs(v - s) for s in RING_SPEEDS_MPS) < 1e-9
        np.testing.assert_allclose(theta[:k], 2 * math.pi * np.arange(k) / k, rtol=0, atol=1e-12)
        np.testing.assert_allclose(theta[k:], 2 * math.pi * (np.arange(n - k) + 0.5) / (n - k), rtol=0, atol=1e-12)
        seen.add((k, r[0], r[-1], turns[0], round(v, 9)))
    assert len(seen) == combos
    assert ring_designs(2, RHO).shape == (360, 7)  # one inner UAV only: the outer ring needs one
    assert ring_designs(1, RHO).shape == (0, 4)


def test_every_ring_design_is_one_the_formation_family_flies():
    from uavrl.physics import Scenario, make_curve

    curve = make_curve("formation", Scenario(N=4), per_uav=["r", "turns", "theta"])
    d = torch.as_tensor(ring_designs(4, RHO), dtype=torch.float64)
    assert bool(curve.feasible(d).all())
    curve.check_params(d)


def _fourier_positions(command: str, t: torch.Tensor) -> torch.Tensor:
    """UAV positions (N, 2, T) of the design a printed ``uavrl.evaluate`` command flies."""
    from uavrl.configuration.config import compose
    from uavrl.configuration.experiment import build_physics

    p = build_physics(compose("evaluate", shlex.split(command)[3:]))
    return p.curve.positions(p.design.reshape(1, -1), t)[0]


def test_printed_circles_fly_the_formation_design_both_ways_round():
    """circles_command: a clockwise UAV (turns -2), an anticlockwise one (turns 3) and one at one lap
    fly, as curve=fourier, the positions the formation family gives their design at every instant
    (to rounding of metres: cos/sin of the same angles summed another way)."""
    from uavrl.physics import Scenario, make_curve

    n = 3
    curve = make_curve("formation", Scenario(N=n), per_uav=["r", "turns", "theta"])
    r, turns, theta, tau = [700.0, 2000.0, 3300.0], [-2.0, 3.0, 1.0], [0.4, 2.0, -1.0], 900.0
    design = torch.tensor([[*r, *turns, *theta, tau]], dtype=torch.float64)
    t = torch.linspace(0.0, 1000.0, 57, dtype=torch.float64)
    want = curve.positions(design, t)[0]
    centres = np.stack([np.array(r) * np.cos(theta), np.array(r) * np.sin(theta)], axis=1)
    command = circles_command(centres, np.array(turns), tau, f" scenario.N={n}")
    got = _fourier_positions(command, t)
    assert got.shape == want.shape
    torch.testing.assert_close(got, want, rtol=0.0, atol=1e-9)


def test_the_rings_method_refuses_a_family_that_cannot_fly_them_and_a_single_uav():
    from uavrl.configuration.config import compose
    from uavrl.configuration.experiment import build_physics
    from uavrl.solvers.front import ring_front_designs

    spiral = build_physics(compose("frontier", ["curve=spiral", "pareto.method=rings"]))
    with pytest.raises(
        ConfigError, match=r"^pareto.method=rings .*curve=spiral curve.per_uav=\[\]: use curve=formation"
    ):
        ring_front_designs(spiral)
    one = build_physics(
        compose("frontier", ["curve=formation", "curve.per_uav=[r,turns,theta]", "scenario.N=1", "pareto.method=rings"])
    )
    with pytest.raises(ConfigError, match=r"scenario.N=1: allowed scenario.N >= 2"):
        ring_front_designs(one)


def test_the_plan_takes_the_rings_by_default_from_two_uavs_on_in_their_own_folder():
    from uavrl.plan.assemble import families_of, family_label
    from uavrl.plan.settings import RINGS, CellSettings, PlanSettings

    s = PlanSettings()
    assert RINGS in s.families and family_label(RINGS, s) == "rings" and s.search_tau
    assert RINGS not in families_of(CellSettings(N=1), s) and RINGS in families_of(CellSettings(N=2), s)
    assert RINGS not in PlanSettings(families=("oval",)).families
    # above plan.families_up_to the dense fronts stop, the rings' construction goes on
    big = PlanSettings(uavs=tuple(range(1, 11)), channels=(0,), families_up_to=8)
    assert families_of(CellSettings(N=9), big) == (RINGS,) and len(families_of(CellSettings(N=8), big)) == 3
    shared = PlanSettings(uavs=(2, 9), channels=(1,), families_up_to=8)  # the rings answer shared cells above 8
    assert families_of(CellSettings(N=9, channels=1), shared) == (RINGS,)
    with pytest.raises(ConfigError, match=r"answered by formations alone \(plan.families has no rings\)"):
        PlanSettings(uavs=(2, 9), channels=(1,), families_up_to=8, families=("oval",))


def test_a_plan_of_rings_answers_a_cap_with_a_design_whose_printed_command_gives_its_numbers(tmp_path):
    """0.1 dB, three UAVs, own channels, T_max <= 100 s: three disks cannot cover the cell at any instant,
    two rings at their own speeds meet the cap (found, within the flight limits, a few W above the
    floor); PLAN.md's command for it, pasted back, reads the same worst T_max and power at the
    report resolution (the validation is the formation family's maps, the command flies curve=fourier
    circles: the same positions to rounding)."""
    import re

    from uavrl.plan.__main__ import main

    out = tmp_path / "plan"
    args = [
        f"plan.dir={out}",
        "plan.uavs=[3]",
        "plan.requirements=[0.1]",
        "plan.channels=[0]",
        "plan.caps=[100]",
        "plan.families=[rings]",
        "env.grid_n=11",
        "env.dt=5",
        "coverage.grid_n=21",
        "coverage.dt=2",
    ]
    assert main(args) == 0
    report = json.loads((out / "plan.json").read_text())
    assert report["families"] == ["rings"] and (out / "cells" / "rings").is_dir()
    (cell,) = report["cells"]
    a = cell["answers"]["100.0"]
    assert a["status"] == "found" and a["family"] == "rings" and a["curve"] == "formation"
    assert a["within_flight_limits"] is True and a["tmax_worst_s"] <= 100.0
    assert 0.0 < a["gap_to_floor_w"] < 20.0  # every ring near the level-flight speed
    md = (out / "PLAN.md").read_text()
    (cmd,) = re.findall(r"^  (python -m uavrl\.evaluate .*)$", md, re.M)
    assert cmd == a["command"] and "curve=fourier" in cmd
    p = subprocess.run(
        [sys.executable, *shlex.split(cmd)[1:], f"hydra.run.dir={tmp_path / 'ev'}"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert got["tmax_worst_s"] == a["tmax_worst_s"]
    assert got["avg_power_w"] == pytest.approx(a["avg_power_w"], rel=1e-9)  # eq. 8 on circles: closed form
    assert got["flight"]["within_limits"] is True


def test_the_ring_constants_are_what_the_docs_state():
    """docs/planning.md states the construction's lists; a change here must change them there."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "planning.md").read_text()
    for name in ("RING_INNER", "RING_INNER_RADII", "RING_OUTER_RADII", "RING_LAPS", "RING_SPEEDS_MPS"):
        value = getattr(formations, name)
        assert f"`{name}` = {', '.join(f'{v:g}' for v in value)}" in text, name


SEVEN = {  # 3 dB, seven UAVs: one circling at 0.35 rho twice per lap of six at 0.7 rho, both at 30 m/s
    "r": [1400.0] + [2800.0] * 6,
    "turns": [2.0] + [1.0] * 6,
    "theta": [0.0] + [2 * math.pi * (j + 0.5) / 6 for j in range(6)],
    "tau": 2 * math.pi * 2800.0 / 30.0,
}


def test_two_rings_at_their_own_speeds_certify_full_coverage_and_print_as_json():
    """The inner UAV's disk covers radii up to 836.4 m at every instant, the outer six the band
    680.8-4169.0 m (R = 2236.5 m at 3 dB): the bands overlap by 155.7 m, so the slack is half of it,
    77.86 m (each band may lose that much at both ends). Rings have no needed radius: null, so the
    JSON line of uavrl.evaluate is valid (a NaN there raised in json.dumps)."""
    from uavrl.physics import CoverageSpec, Scenario, evaluate_designs, make_curve

    curve = make_curve("formation", Scenario(N=7, gamma_db=3.0), per_uav=["r", "turns", "theta"])
    d = torch.tensor([[*SEVEN["r"], *SEVEN["turns"], *SEVEN["theta"], SEVEN["tau"]]], dtype=torch.float64)
    ev = evaluate_designs(curve, d, spec=CoverageSpec(grid_n=21, dt=2.0))
    summary = ev.summary(0)
    cert = summary["cover_certificate"]
    assert cert["status"] == "certified_feasible" and cert["kind"] == "rings" and cert["needed_radius_m"] is None
    inner, outer = sorted(cert["bands_m"])  # the centre's disk (its low end below 0), then the outer band
    assert inner[0] < 0.0 < outer[0] < inner[1] < 4000.0 < outer[1]
    assert cert["slack_m"] == pytest.approx((inner[1] - outer[0]) / 2, abs=1e-9)
    assert cert["slack_m"] == pytest.approx(77.856, abs=1e-3)
    assert float(summary["tmax_worst_s"]) == 0.0
    assert float(summary["avg_power_w"]) == pytest.approx(99.9550255, abs=1e-7)  # docs/planning.md: 99.96 W
    json.dumps(summary, allow_nan=False)


def test_a_cell_whose_certificate_its_design_does_not_give_is_refused_and_a_certified_answer_is_marked():
    """The planner recomputes every stored certificate from its design (a cell.json that claims one
    it does not give, or a certified design that reads a hole, is refused), and a certified rings
    answer carries its certificate, so the fewest table may call it exact."""
    from uavrl.physics import Scenario, make_curve
    from uavrl.physics.certificate import certify
    from uavrl.plan.assemble import _certificate_fault, answer

    curve = make_curve("formation", Scenario(N=7, gamma_db=3.0), per_uav=["r", "turns", "theta"])
    names = curve.param_names
    values = [*SEVEN["r"], *SEVEN["turns"], *SEVEN["theta"], SEVEN["tau"]]
    design = dict(zip(names, values))
    good = certify(curve, torch.tensor([values], dtype=torch.float64)).to_json()
    row = {"design": design, "tmax_worst_s": 0.0, "avg_power_w": 99.96, "flight": {"within_limits": True}}
    assert _certificate_fault(curve, {**row, "certificate": good}) is None
    assert "does not give" in _certificate_fault(curve, row)  # its certificate left out
    assert "is no certificate" in _certificate_fault(curve, {**row, "certificate": "certified"})
    assert "does not give" in _certificate_fault(curve, {**row, "certificate": {**good, "slack_m": 80.0}})
    assert "reads worst T_max 2.0 s" in _certificate_fault(curve, {**row, "certificate": good, "tmax_worst_s": 2.0})
    cell = {
        "covering": {"tmax_zero_impossible": False, "statement": ""},
        "floor_w": 99.8396,
        "curve": "formation",
        "scenario": {"channels": None},
        "validated": [{**row, "certificate": good}],
    }
    a = answer({"rings": cell}, 0.0)
    assert a["family"] == "rings" and a["certified"] is True
    assert a["certificate"] == {"kind": "rings", "slack_m": good["slack_m"], "slack_db": None}
    uncertified = {**cell, "validated": [row]}
    assert "certified" not in answer({"rings": uncertified}, 0.0)


@pytest.mark.parametrize(
    ("n", "inner", "laps", "v", "tmax", "power"),
    [
        (5, 0.2, 3.0, 30.0, 92.1, 100.689178),  # T_max <= 100 s with five
        (8, 0.1, 6.0, 30.0, 28.9, 100.633857),  # <= 30 s with eight
        (10, 0.0125, 6.0, 40.0, 5.6, 156.369630),  # <= 10 s with ten
    ],
)
def test_two_rings_keep_every_t_max_within_the_caps_at_6_db_as_the_docs_say(n, inner, laps, v, tmax, power):
    """docs/planning.md and README: at 6 dB (R = 1582 m, own channels) one UAV at ``inner`` rho
    lapping ``laps`` times per lap of N - 1 at 0.7 rho (``v`` m/s) reads worst T_max ``tmax`` s at the
    report resolution (grid 101, dt 0.1 s, the 1000 s horizon) at ``power`` W, within the flight
    limits: designs of the construction (rows of ring_designs), the default plan's fewest flyable
    answers for caps of 100, 30 and 10 s (fewer than 8 UAVs are certified unable to cover the cell at any
    instant: the proven r_7 = rho/2 > R). The readings are the plan's own (the same evaluator at the same resolution): equal to rounding."""
    from uavrl.physics import CoverageSpec, Scenario, evaluate_designs, make_curve

    r_in, r_out, m = inner * RHO, 0.7 * RHO, n - 1
    rows = ring_designs(n, RHO)
    tau = 2 * math.pi * r_out / v
    want = np.array(
        [r_in] + [r_out] * m + [laps] + [1.0] * m + [0.0] + [2 * math.pi * (j + 0.5) / m for j in range(m)] + [tau]
    )
    assert np.any(np.all(np.isclose(rows, want, rtol=0, atol=1e-9), axis=1))
    curve = make_curve("formation", Scenario(N=n, gamma_db=6.0), per_uav=["r", "turns", "theta"])
    ev = evaluate_designs(curve, torch.as_tensor(want[None, :]), spec=CoverageSpec(grid_n=101, dt=0.1))
    s = ev.summary(0)
    assert float(s["tmax_worst_s"]) == pytest.approx(tmax, abs=1e-9)
    assert float(s["avg_power_w"]) == pytest.approx(power, abs=1e-6)
    assert s["flight"]["within_limits"] is True and s["covering_bound"]["tmax_zero_impossible"] is (n < 8)
