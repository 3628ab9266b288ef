"""Shared channels (scenario.channels): the SINR rule against hand-computed geometries and the
NumPy oracle (uavrl.physics.reference.sinr_covered_mask), and orthogonal channels = the disk model."""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
import torch

from uavrl.core.errors import ConfigError
from uavrl.physics import CoverageSpec, Scenario, evaluate_designs, make_curve, outage_maps, reference, user_grid
from uavrl.physics import native
from uavrl.physics.interference import sinr_covered, sinr_outage_maps

F64 = torch.float64


def oracle(xy: torch.Tensor, pts: torch.Tensor, s: Scenario) -> np.ndarray:
    channels = list(s.channels) if s.channels is not None else list(range(s.N))
    return reference.sinr_covered_mask(
        xy[0].numpy(), pts.numpy(), s.gamma0, s.H, s.gamma_eff, s.coverage_radius_sq, channels
    )


def test_two_uavs_on_one_channel_by_hand():
    # UAVs at x = 0 and x = 2000 m, H = 100 m, gamma0 = 70 dB, gamma = 0.1 dB. A user at x = 500:
    # SNR_s = 1e7 / (1e4 + 2.5e5), SNR_i = 1e7 / (1e4 + 2.25e6): SINR = 38.46 / (1 + 4.425) = 7.09 >= 1.023.
    # A user at x = 1000 (equidistant: served by UAV 0): SINR = 9.90 / (1 + 9.90) = 0.908 < 1.023.
    # A user at x = 3000, served by UAV 1 at 1000 m: SINR = 9.90 / (1 + 1.11) = 4.69 >= 1.023.
    s = Scenario(N=2, channels=(0, 0))
    xy = torch.tensor([[[[0.0, 0.0]], [[2000.0, 0.0]]]], dtype=F64)  # (1, 2, 1, 2)
    pts = torch.tensor([[500.0, 0.0], [1000.0, 0.0], [3000.0, 0.0]], dtype=F64)
    got = sinr_covered(xy, pts, s)[0, :, 0].tolist()
    snr = lambda d: 1e7 / (1e4 + d * d)  # noqa: E731
    by_hand = [
        snr(500) / (1 + snr(1500)) >= s.gamma,
        snr(1000) / (1 + snr(1000)) >= s.gamma,
        snr(1000) / (1 + snr(3000)) >= s.gamma,
    ]
    assert by_hand == [True, False, True] and got == by_hand
    # on two channels there is no interference: each point is covered as in the disk model (R = 3124 m)
    orth = sinr_covered(xy, pts, Scenario(N=2))[0, :, 0].tolist()
    assert orth == [True, True, True]


def test_rate_threshold_formula():
    # gamma_K = 2^(r K) - 1 with r = log2(1 + gamma) / N: K = N gives gamma back, fewer channels less
    s = Scenario(threshold="rate")
    assert s.gamma_eff == s.gamma
    full = Scenario(threshold="rate", channels=(0, 0, 0, 0, 0))
    assert full.gamma_eff == pytest.approx((1 + s.gamma) ** (1 / 5) - 1, rel=1e-12)
    two = Scenario(threshold="rate", channels=(0, 1, 0, 1, 1))
    assert two.n_channels == 2 and two.gamma_eff == pytest.approx((1 + s.gamma) ** (2 / 5) - 1, rel=1e-12)
    assert Scenario(channels=(0, 0, 0, 0, 0)).gamma_eff == s.gamma  # snr mode: gamma whatever K


@pytest.mark.parametrize("channels", [(0, 0, 0, 0, 0), (0, 1, 0, 1, 2), (3, 3, 1, 1, 4)])
@pytest.mark.parametrize("threshold", ["snr", "rate"])
def test_sinr_equals_the_oracle_on_the_paper_families(channels, threshold):
    s = Scenario(channels=channels, threshold=threshold)
    pts, _ = user_grid(s.rho, 9)
    for name in ("spiral", "oval"):
        c = make_curve(name, s)
        t = torch.arange(40, dtype=F64) * 25.0
        xy = c.positions(c.default_design(), t)
        assert np.array_equal(sinr_covered(xy, pts, s)[0].numpy(), oracle(xy, pts, s))


def test_ties_in_distance_and_points_exactly_at_threshold():
    # Integer lattices: two UAVs exactly equidistant from many points (served by the lower index),
    # and points at d^2 = R^2 exactly with no interferer on their channel (the disk test decides).
    s = Scenario(N=3, channels=(0, 1, 0), gamma0_db=10 * math.log10(25.0 + 1e4), gamma_db=0.0)  # R^2 = 25 m^2 + ...
    assert s.coverage_radius_sq == pytest.approx(25.0, rel=1e-9)
    xy = torch.tensor([[[[0.0, 0.0], [4.0, 0.0]], [[6.0, 0.0], [4.0, 3.0]], [[0.0, 8.0], [10.0, 0.0]]]], dtype=F64)
    g = torch.arange(-3, 11, dtype=F64)
    pts = torch.cartesian_prod(g, g)
    assert np.array_equal(sinr_covered(xy, pts, s)[0].numpy(), oracle(xy, pts, s))


def test_orthogonal_channels_give_the_disk_model_bit_for_bit():
    # the SINR path forced on orthogonal channels (I = 0 everywhere) equals the disk kernel's maps
    s = Scenario()
    pts, _ = user_grid(s.rho, 21)
    for name in ("spiral", "oval"):
        c = make_curve(name, s)
        xy = c.positions(c.default_design(), torch.arange(200, dtype=F64) * 5.0)
        for wrap in (False, True):
            pc, tm = sinr_outage_maps(xy, pts, s, 5.0, wrap)
            ref_pc, ref_tm = outage_maps(xy, pts, s.coverage_radius_sq, 5.0, wrap)
            assert torch.equal(pc, ref_pc) and torch.equal(tm, ref_tm)
    # and the evaluator with channels = one each (no reuse) is the paper's model, unchanged
    c = make_curve("spiral", Scenario(channels=(4, 3, 2, 1, 0)))
    a = evaluate_designs(c, c.default_design(), spec=CoverageSpec(grid_n=11, dt=10.0))
    b = evaluate_designs(make_curve("spiral", s), c.default_design(), spec=CoverageSpec(grid_n=11, dt=10.0))
    assert torch.equal(a.cov.pc, b.cov.pc) and torch.equal(a.cov.tmax, b.cov.tmax)


def test_reuse_only_hurts_under_the_snr_threshold():
    # full reuse never covers a point the orthogonal case misses (SINR <= SNR), and loses some here
    spec = CoverageSpec(grid_n=11, dt=10.0)
    c = make_curve("oval", Scenario())
    orth = evaluate_designs(c, c.default_design(), spec=spec)
    full = evaluate_designs(make_curve("oval", Scenario(channels=(0, 0, 0, 0, 0))), c.default_design(), spec=spec)
    assert (full.cov.pc <= orth.cov.pc).all() and (full.cov.pc < orth.cov.pc).any()


def test_bad_channels_give_one_line():
    with pytest.raises(ConfigError, match=r"scenario.channels=\[0, 0\]: one channel per UAV"):
        Scenario(channels=(0, 0))
    with pytest.raises(ConfigError, match="5 is not a channel label: allowed integers 0 .. 4"):
        Scenario(channels=(0, 1, 2, 3, 5))
    with pytest.raises(ConfigError, match="scenario.channels=3: allowed null or a list"):
        Scenario(channels=3)
    with pytest.raises(ConfigError, match="scenario.threshold='both' is not a known option: allowed snr, rate"):
        Scenario(threshold="both")


def native_maps(xy: torch.Tensor, pts: torch.Tensor, s: Scenario, dt: float, wrap: bool, levels, threads: int = 1):
    rule = native.Sinr(s.gamma0, s.H * s.H, s.gamma_eff, tuple(s.channels or range(s.N)))
    count, longest = native.outage_counts(xy, pts, s.coverage_radius_sq, wrap, levels, threads, rule)
    T = xy.shape[2]
    return count.to(F64) / T, longest.to(F64) * dt


def oracle_maps(xy: torch.Tensor, pts: torch.Tensor, s: Scenario, dt: float, wrap: bool):
    cov = oracle(xy, pts, s)
    pc = cov.mean(1)
    tmax = np.array([reference.longest_outage(row, wrap) for row in cov]) * dt
    return pc, tmax


LEVELS = [(1,), (7,), (64, 16, 4), (40, 8), (60, 12, 3, 1), (32, 4), (256, 32, 4)]


@pytest.mark.skipif(not native.available(), reason="no C compiler")
@pytest.mark.parametrize("channels", [(0, 0, 0, 0, 0), (0, 1, 0, 1, 2), (2, 2, 0, 0, 4)])
@pytest.mark.parametrize("threshold", ["snr", "rate"])
def test_the_native_sinr_kernel_equals_the_oracle(channels, threshold):
    # the block bounds may not change a single sample's answer, for any chain of block sizes, on
    # the paper's families (smooth paths) and on random walks (jumps, stops, a NaN-free mess)
    s = Scenario(channels=channels, threshold=threshold)
    pts, _ = user_grid(s.rho, 9)
    g = torch.Generator().manual_seed(zlib.crc32(repr((channels, threshold)).encode()))  # (not str's salted hash)
    walk = torch.cumsum(torch.randn(1, 5, 150, 2, generator=g, dtype=F64) * 300, dim=2)
    walk[:, :, 40:60] = walk[:, :, 40:41]  # standing still
    for xy in [
        make_curve(n, s).positions(make_curve(n, s).default_design(), torch.arange(150, dtype=F64) * 6.0)
        for n in ("spiral", "oval")
    ] + [walk]:
        for wrap in (False, True):
            ref_pc, ref_tm = oracle_maps(xy, pts, s, 6.0, wrap)
            for levels in LEVELS:
                pc, tm = native_maps(xy, pts, s, 6.0, wrap, levels)
                assert np.array_equal(pc[0].numpy(), ref_pc) and np.array_equal(tm[0].numpy(), ref_tm), levels


@pytest.mark.skipif(not native.available(), reason="no C compiler")
def test_native_sinr_on_ties_thresholds_and_threads():
    # the integer lattice of ties and exact thresholds, on every level chain; threads change nothing
    s = Scenario(N=3, channels=(0, 1, 0), gamma0_db=10 * math.log10(25.0 + 1e4), gamma_db=0.0)
    xy = torch.tensor(
        [
            [
                [[0.0, 0.0], [4.0, 0.0], [4.0, 0.0]],
                [[6.0, 0.0], [4.0, 3.0], [6.0, 0.0]],
                [[0.0, 8.0], [10.0, 0.0], [0.0, 8.0]],
            ]
        ],
        dtype=F64,
    )
    g = torch.arange(-3, 11, dtype=F64)
    pts = torch.cartesian_prod(g, g)
    ref_pc, ref_tm = oracle_maps(xy, pts, s, 1.0, False)
    for levels in [(1,), (3,), (2, 1)]:
        pc, tm = native_maps(xy, pts, s, 1.0, False, levels)
        assert np.array_equal(pc[0].numpy(), ref_pc) and np.array_equal(tm[0].numpy(), ref_tm)
    big = Scenario(channels=(0, 0, 1, 1, 0))
    pts, _ = user_grid(big.rho, 15)
    c = make_curve("spiral", big)
    xy = c.positions(c.default_design().repeat(3, 1), torch.arange(300, dtype=F64) * 3.0)
    one = native_maps(xy, pts, big, 3.0, False, (40, 8), threads=1)
    many = native_maps(xy, pts, big, 3.0, False, (40, 8), threads=3)
    assert torch.equal(one[0], many[0]) and torch.equal(one[1], many[1])


@pytest.mark.skipif(not native.available(), reason="no C compiler")
def test_both_backends_give_the_same_shared_channel_maps_through_the_evaluator():
    for channels, threshold in (((0, 0, 0, 0, 0), "snr"), ((0, 1, 0, 1, 1), "rate")):
        s = Scenario(channels=channels, threshold=threshold)
        for name in ("spiral", "oval"):
            c = make_curve(name, s)
            a = evaluate_designs(c, c.default_design(), spec=CoverageSpec(grid_n=15, dt=5.0, backend="native"))
            b = evaluate_designs(c, c.default_design(), spec=CoverageSpec(grid_n=15, dt=5.0, backend="torch"))
            assert torch.equal(a.cov.pc, b.cov.pc) and torch.equal(a.cov.tmax, b.cov.tmax)
