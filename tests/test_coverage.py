"""Coverage maps: the fast block-bounded path against the brute-force reference, and properties."""

import dataclasses
import math
import zlib

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from uavrl.physics import CoverageSpec, Scenario, coverage, evaluate_designs, make_curve, outage_maps, user_grid
from uavrl.physics import reference
from uavrl.physics.coverage import sample_times

F64 = torch.float64
TAU = 1000.0  # s: Table 1's flight period, the default curve.tau
BACKENDS = ["native", "torch"]
CONVENTIONS = [
    ("spiral", {"wrap": "period4"}),
    ("spiral", {"wrap": "period2"}),
    ("spiral", {"wrap": "sawtooth"}),
    *[("oval", {"schedule": s, "traverse": t}) for s in ("delay", "rotate", "both") for t in ("continuous", "jump")],
]


def random_designs(name: str, n: int, gen: torch.Generator) -> torch.Tensor:
    u = torch.rand(n, 2, generator=gen, dtype=F64)
    if name == "spiral":
        return torch.stack((0.2 + 2.0 * u[:, 0], 60.0 * u[:, 1]), -1)
    a = 4000.0 * u[:, 0]
    return torch.stack((a, a + u[:, 1] * (4000.0 - a)), -1)


def test_grid_keeps_rim_points():
    pts, mask = user_grid(4000.0, 101)
    assert pts.shape == (7845, 2) and int(mask.sum()) == 7845
    rim = (pts.norm(dim=-1) - 4000.0).abs() < 1e-6
    # spacing 80 m = rho/50: rim points are the integer solutions of i^2 + j^2 = 50^2, i.e.
    # (0, +-50), (+-50, 0), (+-30, +-40), (+-40, +-30), (+-14, +-48), (+-48, +-14): 20 points
    assert int(rim.sum()) == 20


def test_coverage_radius(scenario):
    # R = sqrt(10^7 / 10^0.01 - 100^2) for gamma0 = 70 dB, gamma = 0.1 dB, H = 100 m.
    assert scenario.coverage_radius == pytest.approx(math.sqrt(1e7 / 10**0.01 - 1e4), rel=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name,opts", CONVENTIONS)
@pytest.mark.parametrize("window", ["horizon", "steady"])
def test_fast_path_equals_brute_force(scenario, name, opts, window, backend):
    # Same test d^2 <= R^2 in float64 on the same samples: the maps must be identical.
    # a seed from the case's text (str hashes are salted per process: zlib's CRC is not)
    gen = torch.Generator().manual_seed(zlib.crc32(repr((name, sorted(opts.items()), window)).encode()))
    curve = make_curve(name, scenario, **opts)
    spec = CoverageSpec(grid_n=17, dt=4.0, window=window, backend=backend)
    params = random_designs(name, 3, gen)
    res = coverage(curve, params, spec)
    t, wrap = sample_times(curve, spec)
    xy = curve.positions(params, t).numpy()
    for b in range(len(params)):
        args = (xy[b], res.points.numpy(), scenario.coverage_radius_sq, spec.dt, wrap)
        pc, tmax = reference.outage_maps(*args)
        np.testing.assert_array_equal(res.pc[b].numpy(), pc)
        np.testing.assert_array_equal(res.tmax[b].numpy(), tmax)
        pc_np, tmax_np = reference.outage_maps_numpy(*args, chunk=7)  # the bench's baseline agrees too
        np.testing.assert_array_equal(pc_np, pc)
        np.testing.assert_array_equal(tmax_np, tmax)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("levels", [(1,), (3,), (8, 4, 2), (64, 16, 4), (64, 8, 1), (1000,), (512, 64, 8)])
def test_block_levels_do_not_change_results(scenario, levels, backend):
    # Blocks only decide which triples are sampled one by one; any block length gives the same maps,
    # including a last block shorter than the others and a block longer than the window.
    curve = make_curve("spiral", scenario)
    pts, _ = user_grid(scenario.rho, 21)
    t = torch.arange(0.0, 1000.0, 2.5, dtype=F64)
    xy = curve.positions(torch.tensor([[0.6, 25.0], [1.3, 5.0]], dtype=F64), t)
    for wrap in (False, True):
        ref = outage_maps(xy, pts, scenario.coverage_radius_sq, 2.5, wrap, levels=(1,), backend="torch")
        got = outage_maps(xy, pts, scenario.coverage_radius_sq, 2.5, wrap, levels=levels, backend=backend)
        assert torch.equal(ref[0], got[0]) and torch.equal(ref[1], got[1])


@settings(max_examples=15, deadline=None)
@given(
    name=st.sampled_from(["spiral", "oval"]),
    seed=st.integers(0, 2**31 - 1),
    window=st.sampled_from(["horizon", "steady"]),
)
def test_probability_and_outage_bounds(scenario, name, seed, window):
    curve = make_curve(name, scenario)
    spec = CoverageSpec(grid_n=15, dt=5.0, window=window)
    res = coverage(curve, random_designs(name, 2, torch.Generator().manual_seed(seed)), spec)
    horizon = TAU if window == "horizon" else float(curve.period(curve.default_design()))
    assert float(res.pc.min()) >= 0.0 and float(res.pc.max()) <= 1.0
    assert float(res.tmax.min()) >= 0.0 and float(res.tmax.max()) <= horizon + 1e-9
    # A point in outage for T_max seconds cannot be covered more than the rest of the time.
    assert bool((res.pc <= 1.0 - res.tmax / horizon + 1e-12).all())


@settings(max_examples=10, deadline=None)
@given(name=st.sampled_from(["spiral", "oval"]), seed=st.integers(0, 2**31 - 1), db=st.floats(0.5, 10.0))
def test_coverage_grows_with_gamma0(name, seed, db):
    # A larger gamma0 enlarges the coverage disk: every covered sample stays covered.
    spec = CoverageSpec(grid_n=15, dt=5.0)
    params = random_designs(name, 2, torch.Generator().manual_seed(seed))
    lo, hi = (coverage(make_curve(name, Scenario(gamma0_db=70.0 + d)), params, spec) for d in (0.0, db))
    assert bool((hi.pc >= lo.pc).all()) and bool((hi.tmax <= lo.tmax).all())


def _rotated_maps(curve, params, spec, angle):
    s = curve.scenario
    pts = torch.rand(60, 2, generator=torch.Generator().manual_seed(7), dtype=F64) * 5000 - 2500
    c, sn = math.cos(angle), math.sin(angle)
    rot = pts @ torch.tensor([[c, sn], [-sn, c]], dtype=F64)
    t, wrap = sample_times(curve, spec)
    xy = curve.positions(params, t)
    return [outage_maps(xy, p, s.coverage_radius_sq, spec.dt, wrap) for p in (pts, rot)]


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), window=st.sampled_from(["horizon", "steady"]), j=st.integers(1, 4))
def test_rotate_schedule_is_n_fold_symmetric(scenario, seed, window, j):
    # Copies rotated by 2 pi i/N with a common start: turning the cell by 2 pi j/N permutes the UAVs.
    curve = make_curve("oval", scenario, schedule="rotate")
    params = random_designs("oval", 1, torch.Generator().manual_seed(seed))
    (pc0, tm0), (pc1, tm1) = _rotated_maps(
        curve, params, CoverageSpec(dt=2.0, window=window), 2 * math.pi * j / scenario.N
    )
    assert torch.equal(pc0, pc1) and torch.equal(tm0, tm1)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), traverse=st.sampled_from(["continuous", "jump"]))
def test_both_schedule_is_n_fold_symmetric_over_a_period(scenario, seed, traverse):
    # Eq. (4): turning the cell by 2 pi/N maps UAV i onto UAV i-1 delayed by tau/N, so over one whole
    # (wrapped) period the statistics are the same; dt divides tau/N so the samples map onto samples.
    curve = make_curve("oval", scenario, schedule="both", traverse=traverse)
    params = random_designs("oval", 1, torch.Generator().manual_seed(seed))
    (pc0, tm0), (pc1, tm1) = _rotated_maps(
        curve, params, CoverageSpec(dt=2.0, window="steady"), 2 * math.pi / scenario.N
    )
    assert torch.allclose(pc0, pc1, atol=0) and torch.equal(tm0, tm1)


def test_spiral_schedule_is_not_n_fold_symmetric(scenario):
    # T_i = i tau/(N+1) with theta_i = 2 pi (i-1)/N: a turn by 2 pi/N is no time shift of the fleet,
    # so maps of the paper's spiral are NOT N-fold symmetric (sector tricks would be wrong here).
    curve = make_curve("spiral", scenario)
    params = torch.tensor([[0.77, 13.4163]], dtype=F64)
    (pc0, _), (pc1, _) = _rotated_maps(curve, params, CoverageSpec(dt=1.0, window="steady"), 2 * math.pi / scenario.N)
    assert float((pc0 - pc1).abs().max()) > 0.01


@pytest.mark.parametrize("name", ["spiral", "oval"])
def test_batched_equals_one_by_one(scenario, name):
    curve = make_curve(name, scenario)
    spec = CoverageSpec(grid_n=21, dt=2.0)
    params = random_designs(name, 5, torch.Generator().manual_seed(3))
    batch = evaluate_designs(curve, params, spec=spec)
    for i in range(len(params)):
        one = evaluate_designs(curve, params[i : i + 1], spec=spec)
        assert torch.equal(batch.cov.pc[i], one.cov.pc[0]) and torch.equal(batch.cov.tmax[i], one.cov.tmax[0])
        assert torch.equal(batch.avg_power_w[i], one.avg_power_w[0])


def test_spec_validation():
    from uavrl.core.errors import ConfigError

    for kw, msg in (
        (dict(dt=0.0), "coverage.dt=0"),
        (dict(grid_n=1), "coverage.grid_n=1"),
        (dict(window="x"), "coverage.window='x'"),
        (dict(hole_threshold=1.5), "coverage.hole_threshold"),
    ):
        with pytest.raises(ConfigError, match=msg):
            dataclasses.replace(CoverageSpec(), **kw)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
@pytest.mark.parametrize("name", ["spiral", "oval"])
def test_cuda_path_equals_cpu(scenario, name):
    # device=cuda runs the same code on the GPU; float64 sampling makes the maps identical.
    curve = make_curve(name, scenario)
    spec = CoverageSpec(grid_n=41, dt=1.0)
    params = random_designs(name, 4, torch.Generator().manual_seed(5))
    cpu, gpu = (evaluate_designs(curve, params, spec=spec, device=d) for d in ("cpu", "cuda"))
    assert torch.equal(cpu.cov.pc, gpu.cov.pc) and torch.equal(cpu.cov.tmax, gpu.cov.tmax)
    assert torch.allclose(cpu.avg_power_w, gpu.avg_power_w, rtol=1e-12)
