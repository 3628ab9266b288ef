"""Fixed-wing flight limits (uavrl.physics.flight) on paths whose numbers are known by hand."""

from __future__ import annotations

import math

import pytest
import torch

from uavrl.core.errors import ConfigError
from uavrl.physics import FlightSpec, Scenario, evaluate_designs, flight_envelope, make_curve
from uavrl.physics.coverage import CoverageSpec
from uavrl.physics.curves.base import Curve, Polar
from uavrl.problems import make_problem
from uavrl.problems.paper_problems import OutageCapConfig

F64 = torch.float64
COARSE = CoverageSpec(grid_n=11, dt=5.0)


def circle(r: float, tau: float) -> tuple[Curve, torch.Tensor]:
    """The oval family's ring a = b = r: every UAV on a circle of radius r (m), one lap per tau (s)."""
    return make_curve("oval", Scenario()), torch.tensor([[r, r, tau]], dtype=F64)


def test_a_ring_reads_its_speed_and_load_factor_exactly():
    # v = 2 pi r / tau, a_n = v^2 / r, n = sqrt(1 + (a_n/g)^2): constant on the ring; the sampled
    # turn between samples (v x heading change / dt) is the same v^2/r to rounding (1e-9 relative:
    # atan2 of products of cosines, far above float64's 1e-16 and far below any physics).
    curve, p = circle(1000.0, 100.0)
    env = flight_envelope(curve, p, FlightSpec(dt=0.5))
    v = 2 * math.pi * 1000.0 / 100.0
    n = math.sqrt(1 + (v * v / 1000.0 / Scenario().g) ** 2)
    assert env["speed_min_mps"].item() == pytest.approx(v, rel=1e-9)
    assert env["speed_max_mps"].item() == pytest.approx(v, rel=1e-9)
    assert env["load_factor_max"].item() == pytest.approx(n, rel=1e-9)
    assert env["radius_max_m"].item() == pytest.approx(1000.0, rel=1e-12)
    assert env["period_s"].item() == 100.0
    # v = 62.8 m/s within [3, 100]; a_n = 3.95 m/s^2 gives n = 1.0779 <= 1.1227: inside throughout
    assert bool(env["within"][0]) and env["time_outside_s"].item() == 0.0


def test_time_outside_counts_the_samples_over_a_limit():
    # a ring too slow for a fixed wing: v = 2 pi 100 / 400 = 1.57 m/s < v_min = 3 m/s all lap long
    curve, p = circle(100.0, 400.0)
    env = flight_envelope(curve, p, FlightSpec(dt=1.0))
    assert env["time_outside_s"].item() == pytest.approx(400.0, rel=1e-12)
    assert not bool(env["within"][0])
    # the same ring with v_min = 1 m/s: inside
    assert flight_envelope(curve, p, FlightSpec(v_min=1.0, dt=1.0))["time_outside_s"].item() == 0.0
    # a tight fast ring over the load limit: r = 500 m at v = 62.8 m/s gives a_n = 7.9 m/s^2, n = 1.28
    curve, p = circle(500.0, 50.0)
    env = flight_envelope(curve, p, FlightSpec(dt=0.1))
    assert env["load_factor_max"].item() == pytest.approx(
        math.sqrt(1 + ((2 * math.pi * 10) ** 2 / 500 / 9.81) ** 2), rel=1e-9
    )
    assert env["time_outside_s"].item() == pytest.approx(50.0, rel=1e-9)


def test_a_fast_gentle_ring_is_outside_on_speed_alone():
    """An oval a = b = 3900 m, tau = 200 s: v = 2 pi 3900 / 200 = 122.5 m/s > v_max = 100 m/s, while
    a_n = v^2 / r = 3.85 m/s^2 gives n = 1.074 <= 1.1227 and the ring stays in the cell: every second
    is outside, on the top speed alone. Guards the top speed never compared (``speed > v_max``
    dropped from the envelope's test)."""
    curve, p = circle(3900.0, 200.0)
    env = flight_envelope(curve, p, FlightSpec(dt=0.5))
    v = 2 * math.pi * 3900.0 / 200.0
    assert env["speed_max_mps"].item() == pytest.approx(v, rel=1e-9)
    assert env["load_factor_max"].item() < FlightSpec().load_max and env["radius_max_m"].item() <= 4000.0
    assert env["time_outside_s"].item() == pytest.approx(200.0, rel=1e-12)
    assert not bool(env["within"][0])
    # the same ring with v_max = 130 m/s: inside throughout
    assert flight_envelope(curve, p, FlightSpec(v_max=130.0, dt=0.5))["time_outside_s"].item() == 0.0


def test_a_period_that_is_no_whole_number_of_steps_counts_its_last_part():
    # 7 s at dt 2 s: samples at 1, 3, 5 (2 s each) and 7 - 6 = 1 s for the last: 7 s in all
    curve, p = circle(100.0, 7.0)  # v = 89.8 m/s, a_n = 80.6 m/s^2: over the load limit all along
    env = flight_envelope(curve, p, FlightSpec(dt=2.0))
    assert env["time_outside_s"].item() == pytest.approx(7.0, rel=1e-12)


def test_the_spirals_centre_and_rim_are_outside_the_limits():
    # radial speed rho / (2 sqrt(u) tau) at the first midpoint sample u = dt / (2 tau): with dt 0.1 s
    # and tau 1000 s that is 4000 / (2 sqrt(5e-5) 1000) = 283 m/s > 100 m/s; the U-turn at the rim
    # (period4: back along Q) turns by pi within one step
    c = make_curve("spiral", Scenario())
    env = flight_envelope(c, c.default_design(), FlightSpec(dt=0.1))
    radial = 4000.0 / (2 * math.sqrt(0.05 / 1000.0) * 1000.0)
    assert env["speed_max_mps"].item() >= radial
    assert env["load_factor_max"].item() > 10.0
    assert 0.0 < env["time_outside_s"].item() < env["period_s"].item() / 10
    assert not bool(env["within"][0])


def test_the_ovals_quarter_joins_are_corners():
    # a < b: the radius is a triangle wave, so the radial velocity flips at every quarter join; the
    # heading jumps by 2 atan(v_r / v_t) there, v_r = 4 (b - a) / tau, v_t = 2 pi q / tau, most at
    # the inner joins q = a. The samples either side sit dt/2 from the join: between them the frame
    # turns by 2 pi dt / tau = 6e-4 rad against the 0.72 rad jump, and speed and radius are read
    # dt/2 away; together under 2e-3 of the corner (the tolerance; the reading is 1.8e-3 below).
    c = make_curve("oval", Scenario())
    a, b, tau, dt = 2510.0, 4000.0, 1000.0, 0.1
    env = flight_envelope(c, torch.tensor([[a, b, tau]], dtype=F64), FlightSpec(dt=dt))
    vr, vt = 4 * (b - a) / tau, 2 * math.pi * a / tau
    jump = 2 * math.atan(vr / vt)
    corner = math.sqrt(vr**2 + vt**2) * jump / dt  # m/s^2 read over the step across the join
    assert env["load_factor_max"].item() == pytest.approx(math.sqrt(1 + (corner / 9.81) ** 2), rel=2e-3)
    # 4 joins a lap, each one step: 0.4 s of 1000 s per UAV
    assert env["time_outside_s"].item() == pytest.approx(4 * dt, rel=1e-9)


class Leaver(Curve):
    """A ring of radius 1.2 rho: outside the cell all the time."""

    name = "leaver"
    params = ()

    def offsets(self, params):
        n = self.scenario.N
        return torch.zeros(1, n, dtype=F64), torch.zeros(1, n, dtype=F64)

    def local_polar(self, params, tl, derivatives=False):
        tau = self.tau_of(params)
        r = torch.full_like(tl, 1.2 * self.scenario.rho)
        psi = 2 * math.pi * tl / tau
        if not derivatives:
            return Polar(r, psi)
        z = torch.zeros_like(tl)
        return Polar(r, psi, z, 2 * math.pi / tau + z, z, z)


def test_a_path_leaving_the_cell_is_outside():
    c = Leaver(Scenario())
    env = flight_envelope(c, torch.tensor([[3000.0]], dtype=F64), FlightSpec(dt=10.0))
    assert env["radius_max_m"].item() == pytest.approx(4800.0, rel=1e-12)
    assert env["time_outside_s"].item() == pytest.approx(3000.0, rel=1e-12)


def test_the_limits_bind_only_when_enforced():
    # P4 with a generous cap: the ring (inside the limits) and the default spiral (outside) are both
    # feasible, until flight.enforce makes the limits a constraint
    problem = make_problem(OutageCapConfig(name="P4", kind="min_power_outage_cap", t_th=1e9))
    ring, p = circle(3000.0, 1000.0)
    spiral = make_curve("spiral", Scenario())
    for enforce, ok_spiral in ((False, True), (True, False)):
        flight = FlightSpec(enforce=enforce)
        assert problem.score(evaluate_designs(ring, p, spec=COARSE, flight=flight))["feasible"].item()
        got = problem.score(evaluate_designs(spiral, spiral.default_design(), spec=COARSE, flight=flight))
        assert got["feasible"].item() is ok_spiral


def test_every_summary_states_its_flight_envelope():
    c = make_curve("spiral", Scenario())
    s = evaluate_designs(c, c.default_design(), spec=COARSE).summary(0)
    f = s["flight"]
    assert f["within_limits"] is False and f["limits"] == {
        "v_min_mps": 3.0,
        "v_max_mps": 100.0,
        "load_max": 1.1224,
        "dt_s": 0.1,
        "enforced": False,
    }
    assert f["speed_max_mps"] > 100.0 and f["period_s"] == 4000.0


def test_bad_limits_name_the_field():
    with pytest.raises(ConfigError, match=r"flight.v_min=120 is out of range: allowed < flight.v_max = 100 \(m/s\)"):
        FlightSpec(v_min=120.0)
    with pytest.raises(ConfigError, match="flight.load_max=0.5 is out of range: allowed >= 1"):
        FlightSpec(load_max=0.5)
    with pytest.raises(ConfigError, match="flight.dt=0 is out of range"):
        FlightSpec(dt=0.0)


def test_an_enforced_search_says_which_limits_its_closest_design_breaks(tmp_path):
    # every spiral needs unbounded speed at its centre: with the limits binding, no design of the box
    # is feasible, and the result says why in its line and in result.json; the ring of the oval box
    # flies within them and is the one feasible kind of oval (a < b has corners at the joins)
    import json

    from helpers import uavrl

    # (the oval at the default flight.dt = 0.1 s: a corner reads as its whole turn within one step,
    # so at a step of 1 s the small corners of a nearly round oval would pass the load limit)
    common = [
        "optimizer=random",
        "budget=12",
        "validate=2",
        "coverage.grid_n=11",
        "coverage.dt=10",
        "env.grid_n=11",
        "env.dt=10",
        "flight.enforce=true",
        "figures=false",
    ]
    p = uavrl("optimize", *common, "flight.dt=1", f"hydra.run.dir={tmp_path / 's'}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "is outside the fixed-wing limits (flight.enforce=true) for" in p.stdout
    res = json.loads((tmp_path / "s" / "result.json").read_text())
    assert res["feasible"] is False and res["flight"]["within_limits"] is False and res["flight"]["limits"]["enforced"]
    p = uavrl("optimize", "curve=oval", "problem=P3a", *common, f"hydra.run.dir={tmp_path / 'o'}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    res = json.loads((tmp_path / "o" / "result.json").read_text())
    # P3a has no constraint of its own: a candidate is feasible exactly when it flies within the
    # limits, and only a ring (a = b, no corners) can
    assert res["candidates"]
    for c in res["candidates"]:
        assert c["feasible"] is c["flight"]["within_limits"], c
        assert not c["feasible"] or c["a"] == c["b"], c


def test_chunks_of_designs_and_time_do_not_change_the_envelope(monkeypatch):
    # designs of three periods (so three sample counts) in passes of a few samples: every turn
    # across a chunk's end, and the last sample's share, must come out as in one pass
    from uavrl.physics import flight

    c = make_curve("oval", Scenario())
    p = torch.tensor(
        [[2510.0, 4000.0, 1000.0], [1000.0, 3000.0, 333.3], [3000.0, 3000.0, 150.0], [0.0, 2000.0, 333.3]], dtype=F64
    )
    whole = flight_envelope(c, p, FlightSpec(dt=0.7))
    for chunk in (5, 37, 4000):
        monkeypatch.setattr(flight, "CHUNK_SAMPLES", chunk)
        got = flight_envelope(c, p, FlightSpec(dt=0.7))
        for k, v in whole.items():
            assert torch.allclose(got[k].double(), v.double(), rtol=1e-12, atol=1e-9), (chunk, k)
    assert whole["time_outside_s"][0] > 0  # the corners are seen (at dt 0.7 s the Oval 2 joins read n = 2.2)


def test_a_flight_step_too_fine_for_the_period_is_refused_before_anything_runs(tmp_path):
    # the spiral's period is 4 tau = 4000 s: at most 10^6 samples means flight.dt >= 0.004 s
    from helpers import uavrl

    p = uavrl("evaluate", "flight.dt=1e-9", f"hydra.run.dir={tmp_path / 'r'}", cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.strip() == (
        "uavrl.evaluate: error: flight.dt=1e-09 is out of range: allowed >= 0.004 (s): at most "
        "1,000,000 samples of the longest period (4000 s)"
    )
    assert not (tmp_path / "r").exists()


class PositionsOnly(Leaver):
    """A ring inside the cell that gives no derivatives (its power is its own closed form)."""

    name = "positions_only"

    def local_polar(self, params, tl, derivatives=False):
        return Polar(torch.full_like(tl, 1000.0), 2 * math.pi * tl / self.tau_of(params))

    def average_power(self, params, method="default", dt=1.0):
        return torch.full(self.complete(params).reshape(-1, self.dim).shape[:1], 150.0, dtype=F64)


def test_a_family_without_derivatives_reports_no_envelope_and_cannot_enforce():
    from uavrl.physics.flight import check_enforceable

    c = PositionsOnly(Scenario())
    s = evaluate_designs(c, torch.tensor([[1000.0]], dtype=F64), spec=COARSE).summary(0)
    assert s["flight"] == {
        "unavailable": "curve=positions_only gives no velocities and accelerations (local_polar "
        "with derivatives), so its flight envelope cannot be read"
    }
    check_enforceable(c, FlightSpec())  # reported only: fine
    with pytest.raises(
        ConfigError,
        match="flight.enforce=true needs velocities and accelerations, and curve=positions_only gives positions only",
    ):
        check_enforceable(c, FlightSpec(enforce=True))


# ---- the searched envelope against the sampled reference -----------------------------------------
def box_designs(curve: Curve, count: int, seed: int) -> torch.Tensor:
    """``count`` designs uniform over the family's whole search box (projected into its feasible set)."""
    g = torch.Generator().manual_seed(seed)
    lo = torch.tensor([p.box[0] for p in curve.params], dtype=F64)
    hi = torch.tensor([p.box[1] for p in curve.params], dtype=F64)
    return curve.project(lo + (hi - lo) * torch.rand(count, curve.dim, generator=g, dtype=F64))


def assert_same_envelope(curve: Curve, params: torch.Tensor, spec: FlightSpec) -> dict:
    """flight_envelope against sampled_envelope (every sample read). The searched envelope reads the
    samples it reads with the reference's arithmetic, so its extremes are the reference's numbers;
    where a quantity is flat over a stretch to 1e-12 (a ring: every sample the same to rounding,
    1e-16) another sample's rounding may be the largest, hence rtol 1e-12. The time outside sums the
    same samples' shares in another order: within 1e-12 of a period (float64 sums of <= 10^6 terms)."""
    from uavrl.physics.flight import sampled_envelope

    got, ref = flight_envelope(curve, params, spec), sampled_envelope(curve, params, spec)
    for k in ("speed_min_mps", "speed_max_mps", "load_factor_max", "radius_max_m", "period_s"):
        torch.testing.assert_close(got[k], ref[k], rtol=1e-12, atol=0.0, msg=lambda m, k=k: f"{k}: {m}")
    torch.testing.assert_close(
        got["time_outside_s"], ref["time_outside_s"], rtol=0.0, atol=1e-12 * float(ref["period_s"].max())
    )
    assert torch.equal(got["within"], ref["within"])
    return ref


@pytest.mark.parametrize(
    "name, options",
    [
        ("spiral", {}),
        ("spiral", {"wrap": "period2"}),
        ("spiral", {"wrap": "sawtooth"}),
        ("oval", {}),
        ("oval", {"traverse": "jump"}),
        ("oval", {"schedule": "rotate"}),
        ("spiral", {"per_uav": ["T", "theta"]}),
        ("spiral", {"per_uav": ["k", "zeta"]}),
        ("oval", {"per_uav": ["T"]}),
        ("formation", {}),
        ("formation", {"per_uav": ["r", "theta"]}),
    ],
)
def test_the_searched_envelope_is_the_sampled_one_over_the_box(name, options):
    """Designs uniform over the whole search box (centres, rims, quarter joins, U-turns and jumps at
    every phase of every UAV), at a step that does not divide the period (0.7 s) and a coarse one:
    the searched envelope gives the sampled reference's numbers."""
    curve = make_curve(name, Scenario(), **options)
    seen_outside = 0
    for dt, count, seed in ((0.7, 4, 1), (3.0, 6, 2)):
        ref = assert_same_envelope(curve, box_designs(curve, count, seed), FlightSpec(dt=dt))
        seen_outside += int((~ref["within"]).sum())
    assert seen_outside > 0  # corners and limits are in play


def test_the_searched_envelope_is_the_sampled_one_at_the_default_step():
    """flight.dt = 0.1 s over Table 2's and Table 3's designs and box designs of both families (at
    Table 1's tau, so that the reference's million samples stay a few seconds)."""
    for name in ("spiral", "oval"):
        curve = make_curve(name, Scenario())
        designs = torch.cat((curve.default_design(), box_designs(curve, 3, 5)))
        designs[:, curve.tau_index] = 1000.0
        assert_same_envelope(curve, designs, FlightSpec(dt=0.1))


def test_the_free_form_envelope_is_the_sampled_one():
    """curve=fourier (each UAV its own path, no corners): the ring of the default design, random
    paths kept over the cell, and a formation of UAVs circling the centre (Fourier.circling_design)."""
    curve = make_curve("fourier", Scenario())
    g = torch.Generator().manual_seed(3)
    base = curve.default_design().repeat(4, 1)
    noise = 300.0 * torch.randn(base.shape, generator=g, dtype=F64)
    noise[:, -1] = 0.0
    xy = torch.tensor([[1000.0 * math.cos(a), 1000.0 * math.sin(a)] for a in range(5)], dtype=F64)
    circling = curve.circling_design(xy, harmonic=[1, 2, 1, 3, 1], sign=[1, -1, 1, 1, -1], tau=600.0)
    designs = torch.cat((base[:1], curve.project(base[1:] + noise[1:]), circling))
    for dt in (0.1, 0.7):
        assert_same_envelope(curve, designs, FlightSpec(dt=dt))


def test_a_spirals_centre_hit_exactly_is_outside_in_both():
    """tau = 298.5 s at dt = 0.5 s: UAV 1 starts at T_1 = tau / 6 = 49.75 s = (99 + 1/2) dt, so its
    sample 99 sits on the centre exactly (u = 0: infinite radial speed), and again 2 tau later (the
    period4 leg back through the centre): an infinite speed and load factor, counted outside."""
    curve = make_curve("spiral", Scenario())
    design = torch.tensor([[0.77, 13.4163, 298.5]], dtype=F64)
    assert 298.5 / 6 == (99 + 0.5) * 0.5
    ref = assert_same_envelope(curve, design, FlightSpec(dt=0.5))
    assert ref["speed_max_mps"].item() == math.inf and ref["load_factor_max"].item() == math.inf


def test_the_envelope_reads_a_few_thousand_samples_a_design(monkeypatch):
    """At flight.dt = 0.1 s the default spiral has 5 x 40 000 samples a period: the searched envelope
    reads under 3 000 of them (the corners, the knots, the cells that decide an extremum or a limit
    crossing) and gives the same numbers. Guards a search that silently reads every sample."""
    curve = make_curve("spiral", Scenario())
    read = []
    real = curve.uav_kinematics

    def counting(params, uav, t, schedule=None):
        read.append(t.numel())
        return real(params, uav, t, schedule)

    monkeypatch.setattr(curve, "uav_kinematics", counting)
    monkeypatch.setattr(curve, "kinematics", lambda *a, **k: pytest.fail("a sampled pass"))
    designs = torch.cat((curve.default_design(), box_designs(curve, 7, 9)))
    flight_envelope(curve, designs, FlightSpec(dt=0.1))
    per_design = sum(read) / 2 / len(designs)  # each read sample and the next one's velocity
    assert per_design < 3000, per_design


def test_the_envelope_speeds_match_finite_differences_of_the_positions():
    """The oval's speeds from central differences of the positions, h = 1e-4 s, at every UAV's
    sample times (none within h of a quarter join): truncation h^2 |Q'''| / 6 / |Q'| ~ 1e-11 and
    rounding ulp(3000 m) / h / |Q'| ~ 1e-10 relative, so 1e-8."""
    curve = make_curve("oval", Scenario())
    p = torch.tensor([[1000.0, 3000.0, 700.0]], dtype=F64)
    dt, h = 0.7, 1e-4
    env = flight_envelope(curve, p, FlightSpec(dt=dt))
    n = math.ceil(700.0 / dt - 1e-9)
    t = (torch.arange(n, dtype=F64) + 0.5) * dt
    start, _ = curve.uav_schedule(p)
    local = torch.remainder(t[None, :] - start[0][:, None], 700.0 / 4)
    assert float(torch.minimum(local, 700.0 / 4 - local).min()) > 10 * h
    diff = (curve.positions(p, t + h) - curve.positions(p, t - h)) / (2 * h)
    speed = torch.hypot(diff[..., 0], diff[..., 1])
    assert env["speed_min_mps"].item() == pytest.approx(float(speed.min()), rel=1e-8)
    assert env["speed_max_mps"].item() == pytest.approx(float(speed.max()), rel=1e-8)
    radius = curve.positions(p, t).norm(dim=-1)
    assert env["radius_max_m"].item() == pytest.approx(float(radius.max()), rel=1e-12)


def test_a_batchs_summaries_take_each_reduction_once(monkeypatch):
    """summary(i) of every design of a batch reads the batch's reductions (worst T_max, coverage,
    hole fraction) once, not once a row (a designs file's rows cost a pass over every map each
    before), and gives the numbers of the tensors themselves."""
    from uavrl.physics.coverage import CoverageResult

    curve = make_curve("spiral", Scenario())
    designs = torch.cat((curve.default_design(), box_designs(curve, 7, 4)))
    designs[:, curve.tau_index] = 1000.0
    ev = evaluate_designs(curve, designs, spec=COARSE, flight=FlightSpec(dt=5.0))
    calls = []
    real = CoverageResult.hole_fraction.fget

    def counted(self):
        calls.append(1)
        return real(self)

    monkeypatch.setattr(CoverageResult, "hole_fraction", property(counted))
    rows = [ev.summary(i) for i in range(len(ev))]
    assert len(calls) == 1
    for i, r in enumerate(rows):
        assert r["tmax_worst_s"] == float(ev.cov.tmax_worst[i]) and r["coverage_mean"] == float(ev.cov.coverage_mean[i])
        assert r["hole_fraction"] == float(real(ev.cov)[i]) and r["avg_power_w"] == float(ev.avg_power_w[i])
        assert r["k"] == float(designs[i, 0]) and r["flight"]["period_s"] == 4000.0


def test_the_command_line_reads_a_files_envelope_in_long_chunks(tmp_path, monkeypatch, capsys):
    """python -m uavrl.evaluate designs=FILE (in this process): 20 designs in batches of 4 get their
    flight envelope from one searched pass over all 20 (ENVELOPE_ROWS), the same rows as each
    design's own envelope, and no figures means matplotlib is never needed."""
    import json
    import sys

    from uavrl import evaluate
    from uavrl.physics import flight

    csv = tmp_path / "d.csv"
    csv.write_text("k,zeta\n" + "".join(f"{0.4 + 0.04 * i},{2 + i}\n" for i in range(20)))
    passes = []
    real = flight.searched_envelope
    monkeypatch.setattr(flight, "searched_envelope", lambda c, p, *a: passes.append(len(p)) or real(c, p, *a))
    monkeypatch.setitem(sys.modules, "uavrl.reporting.plots", None)  # an import of it would fail
    run = tmp_path / "run"
    assert (
        evaluate.main(
            [
                f"designs={csv}",
                "batch=4",
                "coverage.grid_n=11",
                "coverage.dt=50",
                "max_plots=0",
                "flight.dt=0.5",
                f"hydra.run.dir={run}",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert passes == [20]
    rows = [json.loads(x) for x in (run / "results.jsonl").read_text().splitlines()]
    c = make_curve("spiral", Scenario())
    alone = [
        flight.sampled_envelope(c, torch.tensor([[r["k"], r["zeta"], 1000.0]], dtype=F64), FlightSpec(dt=0.5))
        for r in rows[:3]
    ]
    for r, env in zip(rows, alone):
        assert r["flight"]["speed_max_mps"] == pytest.approx(float(env["speed_max_mps"]), rel=1e-12)
        assert r["flight"]["time_outside_s"] == pytest.approx(float(env["time_outside_s"]), rel=1e-12)
