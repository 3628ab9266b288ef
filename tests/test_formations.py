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
        s.c1 * v1**3 + s.c2 / v1 * (1 + (v1 * v1 / 1200.0 / s.g) ** 2), rel=1e-14
    )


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


THRESHOLDS_DB = [0.1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]


def test_the_documented_fleet_table_is_what_the_code_computes():
    """docs/planning.md's fewest-UAV table is fleet_table's output to the character (every bound,
    count, slack, power, period and speed), so a slip in any of them shows."""
    from pathlib import Path

    from uavrl.physics.formations import fleet_table

    doc = (Path(__file__).resolve().parents[1] / "docs" / "planning.md").read_text()
    assert fleet_table(THRESHOLDS_DB) in doc


@pytest.mark.parametrize(("db", "lower", "found"), [(0.1, 4, 4), (3, 6, 6), (4, 8, 8), (6, 8, 10), (10, 17, 25)])
def test_the_fewest_uavs_and_their_bounds(db, lower, found):
    """The lower bound is the least N the proven radii (N <= 7) and the area bound (N >= (rho/R)^2)
    leave open: 0.1 dB R/rho = 0.781 > r_4; 3 dB 0.559 > r_6 = 0.5559 but < r_5; 4 dB 0.498 < r_7 = 1/2;
    6 dB 0.395 (area: 6.4, proven r_7: 8); 10 dB 0.249 (area: 16.2 -> 17). The found formation is
    certified again from scratch here (static or core cover of its own positions)."""
    from uavrl.physics.certificate import core_cover, static_cover
    from uavrl.physics.formations import fewest_uavs

    s = Scenario(gamma_db=db)
    a = fewest_uavs(s)
    assert (a.lower, a.found, a.exact) == (lower, found, lower == found)
    f = a.formation
    assert len(f.centres) == found
    one = f.harmonic == f.harmonic.min()
    r = np.hypot(f.centres[:, 0], f.centres[:, 1])
    again = (
        static_cover(f.centres, s.coverage_radius, s.rho)
        if one.all()
        else core_cover(f.centres[one], r[~one], s.coverage_radius, s.rho)
    )
    assert again.covered and again.slack_m == pytest.approx(f.slack_m, rel=1e-9, abs=1e-9)
    v = 2 * math.pi * f.harmonic * r / f.tau_s
    assert f.power_w == pytest.approx(float(circling_power(v, r, s).mean()), rel=1e-12)
    assert f.power_w >= s.level_flight_min_power


def test_the_printed_formation_reproduces_when_pasted_back(tmp_path):
    """The command printed for 3 dB (python -m uavrl.physics.formations --command 3), run as printed
    at a small grid: its certificate, power and T_max = 0 are the table's."""
    import json
    import shlex
    import subprocess
    import sys

    from uavrl.physics.formations import evaluate_command, fewest_uavs

    cmd = shlex.split(evaluate_command(Scenario(gamma_db=3.0)))
    assert cmd[:3] == ["python", "-m", "uavrl.evaluate"]
    p = subprocess.run(
        [sys.executable, *cmd[1:], "coverage.grid_n=21", "coverage.dt=1", f"hydra.run.dir={tmp_path / 'r'}"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    row = json.loads(p.stdout.strip().splitlines()[-1])
    f = fewest_uavs(Scenario(gamma_db=3.0)).formation
    assert row["cover_certificate"]["status"] == "certified_feasible"
    assert row["cover_certificate"]["slack_m"] == pytest.approx(f.slack_m, rel=1e-6)
    assert row["avg_power_w"] == pytest.approx(f.power_w, rel=1e-9)
    assert row["tmax_worst_s"] == 0.0 and row["flight"]["within_limits"] == f.within


def test_the_formations_command_refuses_bad_input_in_one_line(tmp_path, capsys):
    """A threshold no formation up to 30 meets, one no ground point reaches, a fleet size out of range,
    a search without --out: exit 2 with one error line, and no covers file written."""
    from uavrl.physics.formations import main

    for argv in (["--command", "12"], ["--table", "50"], ["--table", "nan"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("python -m uavrl.physics.formations: error:"), err
    for argv in (["0", "--out", str(tmp_path / "c.json")], ["3"], []):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2
    assert not (tmp_path / "c.json").exists()
    assert main(["3", "--out", str(tmp_path / "c.json"), "--starts", "2"]) == 0
    assert json_ratio(tmp_path / "c.json", 3) == pytest.approx(math.sqrt(3) / 2, rel=2e-3)


def json_ratio(path, n: int) -> float:
    import json

    return json.loads(path.read_text())["covers"][str(n)]["ratio"]


def test_every_formation_pastes_back_into_a_family_that_states_its_laps():
    """MAX_LAPS is what curve=fourier (curve.harmonics) and curve=formation (turns) can state, and no
    formation of Table 1's cell at 0.1-10 dB and N = 1-30 flies more laps per period (inner circles
    would otherwise ask 17-278: curve.harmonics=21 is refused when pasted)."""
    from uavrl.physics.curves.formation import MAX_TURNS
    from uavrl.physics.curves.fourier import Fourier
    from uavrl.physics.formations import MAX_LAPS, formation_of

    high = next(e.high for e in Fourier.extras if e.name == "harmonics")
    assert MAX_LAPS == high == MAX_TURNS
    most = max(
        int(f.harmonic.max())
        for db in THRESHOLDS_DB
        for n in range(1, 31)
        if (f := formation_of(n, Scenario(gamma_db=db))) is not None
    )
    assert most == MAX_LAPS


def test_the_default_plans_formations_at_6_and_10_db_are_what_the_docs_state():
    """docs/planning.md and README (the default plan, N = 1-30): at 6 dB the fewest certified
    formation (10) leaves the flight limits at 2033.11 W and the fewest within them has eleven UAVs at
    153.41 W; at 10 dB no shipped cover of 17-24 UAVs certifies and 25-30 fly within the limits at the
    powers the docs list (not monotone in N). Powers are closed-form eq. (8) on steady circles, so they
    are stated to the printed cent."""
    from uavrl.physics.formations import formation_of

    six = Scenario(gamma_db=6.0)
    ten, eleven = formation_of(10, six), formation_of(11, six)
    assert not ten.within and round(ten.power_w, 2) == 2033.11
    assert eleven.within and round(eleven.power_w, 2) == 153.41
    s10 = Scenario(gamma_db=10.0)
    assert all(formation_of(n, s10) is None for n in range(17, 25))
    got = [formation_of(n, s10) for n in range(25, 31)]
    assert all(f.within for f in got)
    assert [round(f.power_w, 2) for f in got] == [610.90, 449.81, 125.44, 124.63, 118.21, 131.86]
