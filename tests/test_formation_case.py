"""conf/case/P4_formation.yaml: P4 at T_th = 0 s on one regular ring of five UAVs (curve=formation, r and
tau searched, Table 1's cell at 2 dB), whose ground truth is certified in closed form
(``case.truth: certified``; :func:`uavrl.physics.formations.ring_optimum`, :func:`uavrl.compare.certified_truth`).

The closed form is checked against a brute force over radius (the grid-free certificate decides
coverage) and period (the family's own power, minimised numerically); tolerances: the radius grid's
step times the power's slope in r (|dP/dr| = 2 c2 v^3 / (g^2 r^3), about 8e-5 W/m here)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
import yaml
from scipy.optimize import minimize_scalar

from uavrl.compare.__main__ import comparison_phases, main
from uavrl.compare.assemble import assemble, case_physics
from uavrl.compare.settings import CERTIFIED, CompareSettings
from uavrl.compare.truth import certified_truth, truth_kind
from uavrl.configuration.config import compose
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import build_physics
from uavrl.physics import make_curve
from uavrl.physics.certificate import CERT_MARGIN_M, static_cover
from uavrl.physics.formations import KNIFE_EDGE, best_period, circling_power, formation_of, ring_optimum, ring_speed
from uavrl.shell.runs import RunFolder

CASE = "P4_formation"
COARSE = ["coverage.grid_n=21", "coverage.dt=2", "env.grid_n=11", "env.dt=5"]
"""Resolutions small enough for a test: the binding point (the cell's centre) is on every odd grid."""


def scenario():
    return build_physics(compose("compare", [f"case={CASE}"])).scenario


def ring(r: float, n: int = 5) -> np.ndarray:
    ang = 2 * np.pi * np.arange(1, n + 1) / n
    return r * np.stack((np.cos(ang), np.sin(ang)), -1)


def test_the_case_composes_for_compare_train_and_optimize():
    for entry in ("compare", "train", "optimize"):
        cfg = compose(entry, [f"case={CASE}"])
        assert cfg.case.name == CASE and cfg.case.truth == CERTIFIED
        assert cfg.problem.name == "P4" and cfg.problem.t_th == 0.0
        assert cfg.curve.name == "formation" and list(cfg.curve.search) == ["r", "tau"] and not cfg.curve.per_uav
        assert cfg.scenario.gamma_db == 2.0 and cfg.scenario.N == 5
    # run on its own (case=P4_formation): the default preset's cases are those docs/compare.md reports
    for preset in ("default", "quick"):
        assert CASE not in yaml.safe_load(open(f"conf/compare/{preset}.yaml"))["compare"]["cases"]


def test_the_closed_form_optimum_is_the_brute_force_over_radius_and_period():
    """The largest and least radius of a ring the certificate certifies (0.05 m grid), and at each
    certified radius the family's power minimised over tau: the closed form's radii, period and power."""
    s = scenario()
    opt = ring_optimum(s, 1.0, (50.0, 4000.0), (100.0, 4000.0))
    assert opt is not None
    step = 0.05
    radii = np.arange(2300.0, 2560.0, step)
    covered = np.array([static_cover(ring(r), s.coverage_radius, s.rho).covered for r in radii])
    ok = radii[covered]
    assert ok.max() == pytest.approx(opt.radius_high_m, abs=step + CERT_MARGIN_M)
    # at the rim the 1 mm of slack the certificate asks is 1 mm of distance: in r, that over
    # |d distance / d r| = |r - rho cos(pi/5)| / R
    per_m = abs(opt.radius_low_m - s.rho * math.cos(math.pi / 5)) / s.coverage_radius
    assert ok.min() == pytest.approx(opt.radius_low_m, abs=step + CERT_MARGIN_M / per_m)
    assert np.all(np.diff(np.flatnonzero(covered)) == 1)  # one interval of radii
    curve = make_curve("formation", s)

    def least(r: float) -> tuple[float, float]:
        f = lambda tau: float(curve.average_power(torch.tensor([[r, 1.0, tau]], dtype=torch.float64)))  # noqa: E731
        res = minimize_scalar(f, bounds=(100.0, 4000.0), method="bounded", options={"xatol": 1e-7})
        return float(res.x), float(res.fun)

    best = [least(float(r)) for r in ok[:: max(1, len(ok) // 40)]] + [least(float(ok.max()))]
    powers = [p for _, p in best]
    slope = 2 * s.c2 * opt.speed_mps**3 / (s.g**2 * opt.radius_m**3)  # |dP/dr| in W/m
    assert min(powers) >= opt.infimum_w - 1e-9  # nothing certified is cheaper than the closed form
    assert min(powers) == pytest.approx(opt.infimum_w, abs=slope * (step + CERT_MARGIN_M) + 1e-9)
    assert powers[-1] == min(powers)  # the power falls with r: the optimum is the largest radius
    tau, power = least(opt.radius_m)
    assert tau == pytest.approx(opt.tau_s, abs=1e-3) and power == pytest.approx(opt.power_w, rel=1e-12)
    # the certified design: the largest radius less 2.5 mm, certified; a centimetre out is not
    assert opt.radius_m == opt.radius_high_m - KNIFE_EDGE * CERT_MARGIN_M
    assert static_cover(ring(opt.radius_m), s.coverage_radius, s.rho).covered
    assert not static_cover(ring(opt.radius_high_m + 0.01), s.coverage_radius, s.rho).covered
    # the same as the planner's numeric best period for that ring, and eq. (16) at the closed-form speed
    p = best_period(np.full(5, opt.radius_m), s)
    assert p.power_w == pytest.approx(opt.power_w, rel=1e-10) and p.tau_s == pytest.approx(opt.tau_s, rel=1e-6)
    v = ring_speed(opt.radius_m, s)
    assert float(circling_power(v, opt.radius_m, s)) == pytest.approx(4 * s.c2 / (3 * v), rel=1e-12)


def test_the_documented_numbers():
    """docs/compare.md and conf/case/P4_formation.yaml quote these (R = 2509.895 m at 2 dB)."""
    s = scenario()
    opt = ring_optimum(s, 1.0, (50.0, 4000.0), (100.0, 4000.0))
    assert s.coverage_radius == pytest.approx(2509.895, abs=5e-4)
    assert opt.radius_high_m == pytest.approx(s.coverage_radius, rel=1e-15)  # the centre binds
    assert opt.radius_low_m == pytest.approx(2357.598, abs=5e-4)
    half = math.pi / 5
    assert opt.radius_low_m == pytest.approx(
        s.rho * math.cos(half) - math.sqrt(s.coverage_radius**2 - (s.rho * math.sin(half)) ** 2), rel=1e-12
    )
    assert round(opt.infimum_w, 4) == 99.9402 and round(opt.tau_s, 2) == 525.36 and round(opt.speed_mps, 3) == 30.018
    assert opt.power_w - opt.infimum_w == pytest.approx(2e-7, rel=0.05)
    assert (
        round(s.level_flight_min_power, 4) == 99.8396 and round(opt.infimum_w - s.level_flight_min_power, 4) == 0.1005
    )
    assert round(100 * (opt.radius_high_m - opt.radius_low_m) / (4000.0 - 50.0), 1) == 3.9  # of the box's radii
    assert round(math.sqrt(1 + (opt.speed_mps**2 / (opt.radius_m * s.g)) ** 2), 4) == 1.0007
    # the planner's five at 2 dB fly this ring (formations.widest_ring), not the least covering
    # radius's cover (101.73 W)
    flown = formation_of(5, s)
    assert flown.power_w == pytest.approx(opt.power_w, rel=1e-9) and flown.within
    assert np.hypot(*flown.centres.T) == pytest.approx(np.full(5, opt.radius_m), rel=1e-12)


def test_its_truth_is_the_certified_design_and_the_comparison_reads_it(tmp_path):
    """No truth job runs for the case; compare's ground truth is the certified design validated at
    the report resolution, and a job's result equal to it has a gap of 0."""
    assert truth_kind(CASE, COARSE) == CERTIFIED
    c = CompareSettings(cases=(CASE, "P1"), solvers=("cmaes",), seeds=1, dir=str(tmp_path))
    phases = comparison_phases(c, COARSE)
    truth_phase = [p for p in phases if p.name == "truth"][0]
    assert "case=P1" in truth_phase.overrides and not any(CASE in a for a in truth_phase.overrides)
    t = certified_truth(CASE, COARSE)
    opt = ring_optimum(scenario(), 1.0, (50.0, 4000.0), (100.0, 4000.0))
    assert t.extra["truth_kind"] == CERTIFIED and t.feasible and t.best.tmax_worst_s == 0.0
    assert t.design["r"] == opt.radius_m and t.design["tau"] == opt.tau_s
    assert t.best.objective == pytest.approx(opt.power_w, rel=1e-12)
    assert t.best.numbers["cover_certificate"]["status"] == "certified_feasible"
    job = tmp_path / "jobs" / CASE / "cmaes" / "s0"
    RunFolder(job).write_json("result.json", {**t.to_json(), "seed": 0})
    c = CompareSettings(cases=(CASE,), solvers=("cmaes",), seeds=1, dir=str(tmp_path))
    report = assemble(tmp_path, c, case_physics(COARSE), {CASE: CERTIFIED}, {CASE: t})
    case = report["cases"][CASE]
    assert case["truth"]["kind"] == CERTIFIED and case["truth"]["objective"] == t.best.objective
    assert case["solvers"]["cmaes"]["gap_mean"] == 0.0 and report["beats_truth"] == []
    md = (tmp_path / "COMPARE.md").read_text()
    assert "(certified)" in md and "the certified optimum (closed form: r = 2509.895 m less 2.5 mm" in md
    assert json.loads((tmp_path / "compare.json").read_text())["cases"][CASE]["truth"]["kind"] == CERTIFIED


def test_a_certified_truth_where_no_closed_form_applies_is_one_line(tmp_path, capsys):
    with pytest.raises(
        ConfigError,
        match=r"^case P1: case.truth=certified: allowed for P4 at problem.t_th=0 on "
        r"curve=formation with curve.search=\[r,tau\]",
    ):
        certified_truth("P1", COARSE)
    out = tmp_path / "cmp"
    assert main(["case=P1", "case.truth=certified", f"compare.dir={out}", *COARSE]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uavrl.compare: error: case P1: case.truth=certified: allowed")
    assert not out.exists()
