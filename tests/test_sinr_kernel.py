"""The native SINR kernel's float block bounds (uavrl/physics/native/outage.c, "Block bounds in
float"): points a hair either side of the coverage edge, values outside float's range, and the
work the bounds save. The maps must equal the NumPy oracle (reference.sinr_covered_mask) sample for
sample; stationary UAVs make every block's reach a few mm, so the bounds alone decide a block and
any margin taken on the wrong side shows as a wrong sample."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from uavrl.physics import Scenario, make_curve, native, reference, user_grid
from uavrl.physics.coverage import sinr_levels

F64 = torch.float64
pytestmark = pytest.mark.skipif(not native.available(), reason="no C compiler")

CHAINS = [(32, 4), (8,), (16, 2), (256, 32, 4)]


def oracle_counts(xy: torch.Tensor, pts: torch.Tensor, s: Scenario) -> np.ndarray:
    cov = reference.sinr_covered_mask(
        xy[0].numpy(), pts.numpy(), s.gamma0, s.H, s.gamma_eff, s.coverage_radius_sq, list(s.channels)
    )
    return cov.sum(1)


def kernel_counts(xy: torch.Tensor, pts: torch.Tensor, s: Scenario, levels: tuple[int, ...]) -> np.ndarray:
    rule = native.Sinr(s.gamma0, s.H * s.H, s.gamma_eff, tuple(s.channels))
    count, _ = native.outage_counts(xy, pts, s.coverage_radius_sq, False, levels, 1, rule)
    return count[0].numpy()


def sinr_at(p: np.ndarray, uavs: np.ndarray, s: Scenario) -> float:
    """SINR of the closest UAV (all on one channel) at ground point p, in double."""
    snr = s.gamma0 / (s.H * s.H + ((uavs - p) ** 2).sum(1))
    k = int(np.argmax(snr))
    return float(snr[k] / (1.0 + snr.sum() - snr[k]))


def edge_distance(uavs: np.ndarray, s: Scenario, direction: np.ndarray) -> float:
    """Distance (m) from UAV 0 along ``direction`` at which its SINR falls to gamma (bisection)."""
    lo, hi = 0.0, math.sqrt(s.coverage_radius_sq)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if sinr_at(uavs[0] + mid * direction, uavs, s) >= s.gamma_eff else (lo, mid)
    return lo


OFFSETS = [-1e-3, -3e-4, -1e-4, -5e-5, -2e-5, -1e-5, -1e-6, -1e-8, 0.0, 1e-8, 1e-6, 1e-5, 2e-5, 5e-5, 1e-4, 3e-4, 1e-3]


def stationary(uavs: np.ndarray, T: int) -> torch.Tensor:
    return torch.tensor(uavs, dtype=F64)[None, :, None, :].expand(1, len(uavs), T, 2).contiguous()


def test_points_a_hair_either_side_of_the_sinr_edge():
    # five stationary UAVs on one channel; points along eight rays from UAV 0 at relative offsets
    # of 1e-8 to 1e-3 from the SINR edge: inside the float bounds' margins (FLOAT_SLACK 1e-4)
    # the kernel must compute the samples, outside them its verdict must be the exact one
    s = Scenario(channels=(0, 0, 0, 0, 0))
    uavs = np.array([[0.0, 0.0], [2400.0, 300.0], [-1800.0, 1900.0], [-500.0, -2600.0], [3000.0, -2500.0]])
    pts = []
    for a in np.linspace(0.0, 2 * math.pi, 8, endpoint=False):
        u = np.array([math.cos(a), math.sin(a)])
        d = edge_distance(uavs, s, u)
        pts += [uavs[0] + d * (1.0 + off) * u for off in OFFSETS]
    pts = torch.tensor(np.array(pts), dtype=F64)
    xy = stationary(uavs, 64)
    want = oracle_counts(xy, pts, s)
    assert 0 < (want > 0).sum() < len(want)  # both sides of the edge are present
    for levels in CHAINS:
        assert np.array_equal(kernel_counts(xy, pts, s, levels), want), levels


def test_points_a_hair_either_side_of_the_disk_edge_under_a_partition():
    # channels (0, 1, 1): UAV 0 alone is tested by the disk d^2 <= R^2; UAVs 1 and 2 share one
    s = Scenario(N=3, channels=(0, 1, 1))
    R = math.sqrt(s.coverage_radius_sq)
    uavs = np.array([[0.0, 0.0], [9000.0, 0.0], [9000.0, 2500.0]])
    pts = [
        [R * (1.0 + off) * math.cos(a), R * (1.0 + off) * math.sin(a)]
        for a in np.linspace(0.3, 2 * math.pi, 6, endpoint=False)
        for off in OFFSETS
    ]
    pts = torch.tensor(pts, dtype=F64)
    xy = stationary(uavs, 40)
    want = oracle_counts(xy, pts, s)
    assert 0 < (want > 0).sum() < len(want)
    for levels in CHAINS:
        assert np.array_equal(kernel_counts(xy, pts, s, levels), want), levels


@pytest.mark.parametrize("case", ["gamma0", "far points", "far uavs"])
def test_values_outside_the_float_range_are_computed_exactly(case):
    # gamma0 = 10^25 (over 1e20), the points 2e11 m away from the UAVs, or the UAVs 2e11 m away:
    # the float bounds step aside and every sample is computed (with slow, smooth flights the
    # bounds would otherwise decide most blocks); the maps are still the oracle's
    s = Scenario(channels=(0, 0, 0), N=3, gamma0_db=250.0 if case == "gamma0" else 70.0)
    g = torch.Generator().manual_seed(3)
    xy = torch.cumsum(torch.randn(1, 3, 48, 2, generator=g, dtype=F64) * 20.0, dim=2) + torch.tensor([[1e3, 0.0]])
    pts, _ = user_grid(s.rho, 7)
    if case == "far points":
        pts = pts + 2e11
    if case == "far uavs":
        xy = xy + 2e11
    want = oracle_counts(xy, pts, s)
    assert np.array_equal(kernel_counts(xy, pts, s, (8, 2)), want)
    assert native.LAST_WORK["sample_tests"] == pts.shape[0] * 48  # no block was decided by bounds
    if case == "gamma0":  # the same flights at gamma0 = 70 dB: bounds decide
        near = Scenario(channels=(0, 0, 0), N=3)
        kernel_counts(xy, pts, near, (8, 2))
        assert native.LAST_WORK["sample_tests"] < 0.5 * pts.shape[0] * 48


@pytest.mark.parametrize("channels", [(0, 0, 0, 0), (0, 1, 1, 0), (0, 1, 2, 3)])
def test_samples_that_are_not_finite(channels):
    # a UAV at NaN or infinity at some samples: never the server (unless UAV 0 is), a NaN in the
    # interference makes the SINR NaN (not covered); blocks holding such a sample are never decided
    # by bounds, which treat positions as numbers
    s = Scenario(N=4, channels=channels)
    c = make_curve("oval", s)
    xy = c.positions(c.default_design(), torch.arange(96, dtype=F64) * 4.0).clone()
    xy[0, 2, 10:13] = float("nan")
    xy[0, 1, 30] = float("inf")
    xy[0, 0, 50:52, 0] = float("nan")
    pts, _ = user_grid(s.rho, 13)
    want = oracle_counts(xy, pts, s)
    for levels in CHAINS:
        assert np.array_equal(kernel_counts(xy, pts, s, levels), want), levels


def test_a_nan_interferer_beside_a_point_right_under_its_server():
    # a point 30 m from a stationary UAV (at gamma = -10 dB its SINR is above gamma whatever the
    # others do, were they anywhere: 917 >= 0.1 (1 + 1000 + ...)) while another UAV on its channel
    # is at NaN for a few samples: those samples are not covered (a NaN in the interference), the
    # others are
    s = Scenario(N=3, channels=(0, 0, 0), gamma_db=-10.0)
    xy = stationary(np.array([[0.0, 0.0], [2500.0, 0.0], [-2500.0, 900.0]]), 64).clone()
    xy[0, 1, 20:23] = float("nan")
    pts = torch.tensor([[30.0, 0.0], [0.0, -30.0], [1200.0, 0.0]], dtype=F64)
    want = oracle_counts(xy, pts, s)
    assert want[0] == 61 and want[1] == 61  # covered but at the three NaN samples
    for levels in CHAINS:
        assert np.array_equal(kernel_counts(xy, pts, s, levels), want), levels


def test_the_bounds_decide_most_of_the_samples():
    # the paper's spiral with full reuse at dt 1 s: a point's coverage changes about 19 times per
    # period, each change costing at least one block of 4 samples computed (about 8 % of the
    # samples); the rest is decided a block at a time. A kernel whose bounds never decide would
    # still be exact, only much slower: it computes them all
    s = Scenario(channels=(0, 0, 0, 0, 0))
    c = make_curve("spiral", s)
    xy = c.positions(c.default_design(), torch.arange(1000, dtype=F64))
    pts, _ = user_grid(s.rho, 21)
    kernel_counts(xy, pts, s, sinr_levels(1.0))
    assert native.LAST_WORK["sample_tests"] < 0.2 * pts.shape[0] * 1000


def test_the_sinr_chain():
    # eight children per block down to four samples, the top block at most 38.4 s long
    assert sinr_levels(1.0) == (32, 4)
    assert sinr_levels(0.1) == (256, 32, 4)
    assert sinr_levels(5.0) == (4,)
    assert sinr_levels(0.01) == (2048, 256, 32, 4)


@pytest.mark.parametrize("channels", [(0,) * 10, (0, 1, 2, 0, 1, 2, 0, 1, 2, 3), (0,) * 8])
def test_fleets_beyond_and_at_the_unrolled_sizes(channels):
    # the kernel has copies for 1 to 8 UAVs and one that reads N at run time: 10 UAVs on one
    # channel and on four, 8 on one; random walks about scattered starts
    N = len(channels)
    s = Scenario(N=N, channels=channels)
    g = torch.Generator().manual_seed(N)
    xy = (
        torch.cumsum(torch.randn(1, N, 120, 2, generator=g, dtype=F64) * 60.0, dim=2)
        + torch.randn(1, N, 1, 2, generator=g, dtype=F64) * 2000.0
    )
    pts, _ = user_grid(s.rho, 11)
    want = oracle_counts(xy, pts, s)
    for levels in CHAINS:
        assert np.array_equal(kernel_counts(xy, pts, s, levels), want), levels
        assert native.LAST_WORK["sample_tests"] < pts.shape[0] * 120  # bounds decided some blocks


@pytest.mark.parametrize("isa", sorted(native.ISAS))
def test_every_instruction_set_build_gives_the_same_maps(isa, monkeypatch):
    # the SINR routines are cloned per instruction set and the CPU's best is chosen at load, so a
    # machine runs one clone only: a build of each set alone runs the edge, non-finite and fleet
    # cases above and a moving fleet on one and on two channels, against the oracle
    try:
        lib = native.library_for(isa)
    except native.NativeUnavailable as e:
        pytest.skip(str(e))
    monkeypatch.setattr(native, "library", lambda: lib)
    test_points_a_hair_either_side_of_the_sinr_edge()
    test_points_a_hair_either_side_of_the_disk_edge_under_a_partition()
    for channels in [(0, 0, 0, 0), (0, 1, 1, 0)]:
        test_samples_that_are_not_finite(channels)
    test_fleets_beyond_and_at_the_unrolled_sizes((0, 1, 2, 0, 1, 2, 0, 1, 2, 3))
    for channels in [(0,) * 5, (0, 1, 0, 1, 0)]:
        s = Scenario(channels=channels)
        c = make_curve("spiral", s)
        xy = c.positions(c.default_design(), torch.arange(200, dtype=F64) * 2.5)
        pts, _ = user_grid(s.rho, 15)
        want = oracle_counts(xy, pts, s)
        for levels in [(32, 4), (256, 32, 4)]:
            assert np.array_equal(kernel_counts(xy, pts, s, levels), want), (channels, levels)


def test_the_instruction_set_a_cpu_runs(monkeypatch):
    # the widest set whose flags the CPU lists; a build for a set it lacks is refused, not run
    v4 = "avx2 avx512f avx512bw avx512cd avx512dq avx512vl"
    for flags, want in [
        (v4, "x86-64-v4"),
        ("sse2 avx avx2 avx512f", "avx2"),
        ("sse2 avx", "baseline"),
        ("", "baseline"),
    ]:
        monkeypatch.setattr(native, "cpu_info", lambda f=flags: {"flags": f})
        if native.platform.machine() == "x86_64" and native.platform.system() == "Linux":
            assert native.best_isa() == want, flags
    monkeypatch.setattr(native, "cpu_info", lambda: {"flags": "sse2 avx"})
    with pytest.raises(native.NativeUnavailable):
        native.library_for("avx2")
    with pytest.raises(ValueError, match="isa must be one of"):
        native.library_for("sse5")


def sinr_at_sample(p: np.ndarray, uavs: np.ndarray, s: Scenario) -> float:
    """SINR at ground point p of UAV 0 with the UAVs on the channels of ``s`` (UAV 0's mates interfering;
    alone on its channel: gamma R'^2 / d'^2 with the slant distances, gamma at the disk's edge)."""
    snr = s.gamma0 / (s.H * s.H + ((uavs - p) ** 2).sum(1))
    mates = [j for j in range(1, len(uavs)) if s.channels[j] == s.channels[0]]
    if not mates:  # alone: the disk test d^2 <= R^2, as a ratio that reaches gamma at the disk's edge
        return float(s.gamma_eff * snr[0] * (s.H * s.H + s.coverage_radius_sq) / s.gamma0)
    return float(snr[0] / (1.0 + snr[mates].sum()))


def edge_on_x(uavs: np.ndarray, s: Scenario) -> float:
    """x (m) on the x axis where UAV 0's SINR (its SNR against the disk's where it is alone) falls to gamma."""
    lo, hi = 0.0, 2.0 * math.sqrt(s.coverage_radius_sq)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if sinr_at_sample(np.array([mid, 0.0]), uavs, s) >= s.gamma_eff else (lo, mid)
    return lo


@pytest.mark.parametrize("channels", [(0, 0, 0), (0, 1, 1)])
def test_a_box_decides_blocks_a_hair_either_side_of_its_worst_sample(channels):
    # UAV 0 moves along y only (y = -a, 0, a, 0 in every block of 4 samples), the others stand
    # still: per block its box is a segment, so the bounds on the x axis are exact: the farthest
    # sample is at (0, +-a), the nearest at (0, 0). A point inside the edge of the farthest sample
    # is covered throughout and one beyond the edge of the nearest in outage throughout, and the
    # bounds must say so without computing a sample (a disk of radius a would decide neither
    # within 2 % of the edges); points between the two edges, and a hair either side of them, must
    # be the oracle's. Guards the box's axis terms: dropping the y width, or max(a - w, 0) taken
    # as a - w, decides points between the edges wrongly; a width counted twice leaves the
    # decided points undecided.
    s = Scenario(N=3, channels=channels)
    a = 500.0
    still = (
        np.array([[9000.0, 0.0], [9000.0, 2500.0]]) if channels[1] else np.array([[5200.0, 2600.0], [-3100.0, -3900.0]])
    )
    far = edge_on_x(np.vstack([[0.0, a], still]), s)  # the edge of the sample farthest from the x axis
    near = edge_on_x(np.vstack([[0.0, 0.0], still]), s)
    assert near * (1 - 1e-2) > far  # the two edges lie well apart
    T = 64
    y = np.array([-a, 0.0, a, 0.0])[np.arange(T) % 4]
    xy = torch.tensor(np.vstack([np.stack([np.zeros(T), y], 1)[None], np.repeat(still[:, None], T, 1)]), dtype=F64)[
        None
    ]
    xy = xy.contiguous()
    decided = [far * (1.0 - off) for off in (1e-3, 3e-3, 1e-2)] + [near * (1.0 + off) for off in (1e-3, 3e-3, 1e-2)]
    close = [e * (1.0 + off) for e in (far, near) for off in OFFSETS] + list(np.linspace(far, near, 9))
    for xs in (decided, close):
        pts = torch.tensor([[x, 0.0] for x in xs], dtype=F64)
        want = oracle_counts(xy, pts, s)
        for levels in [(4,), (32, 4), (16, 4)]:
            assert np.array_equal(kernel_counts(xy, pts, s, levels), want), (xs is decided, levels)
            if xs is decided:
                assert list(want) == [T] * 3 + [0] * 3  # covered throughout, then in outage throughout
                assert native.LAST_WORK["sample_tests"] == 0, levels  # every block decided by its bounds


def covered_at(p: np.ndarray, uavs: np.ndarray, s: Scenario) -> bool:
    """Whether ground point p is covered by its closest UAV under full reuse (double)."""
    return sinr_at(p, uavs, s) >= s.gamma_eff


def edge_along(direction: np.ndarray, reach: float, uavs: np.ndarray, s: Scenario) -> float:
    """Distance (m) from the origin along ``direction`` (within ``reach``, where the coverage differs
    from the origin's) at which it changes, by bisection."""
    lo, hi = 0.0, reach
    c0 = covered_at(np.zeros(2), uavs, s)
    assert covered_at(reach * direction, uavs, s) != c0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if covered_at(mid * direction, uavs, s) == c0 else (lo, mid)
    return lo


@pytest.mark.parametrize(
    "gamma_db,delta,want,directions", [(0.1, 35.0, 0, ((1.0, 0.0), (-1.0, 0.0))), (-3.0, 100.0, 64, ((0.0, -1.0),))]
)
def test_full_reuse_blocks_whose_server_changes_are_decided_per_candidate(gamma_db, delta, want, directions):
    # every UAV on one channel; UAVs 0 and 1 stand at x = -a and a and sway together by +-delta
    # from sample to sample, UAV 2 stands far off: near the origin the closest UAV alternates
    # between 0 and 1 in every block, both are candidates. Each candidate's own test (its signal
    # against the others' bounds) decides such a block: in outage throughout at a threshold of
    # 0.1 dB (two equal signals give about 0 dB), covered throughout at -3 dB; the fleet-total
    # test alone decides neither (it counts the server's spread twice), so these points fail on
    # the kernel without the per-candidate test (samples computed). Points a hair either side of
    # the coverage edges of both sway positions (on the x axis at 0.1 dB, on the y axis at -3 dB;
    # two candidates there too) must be the oracle's. Guards the candidate's test: taking the
    # others' least interference as the fleet's total (not less the candidate's own least signal)
    # finds covered points in outage.
    s = Scenario(N=3, channels=(0, 0, 0), gamma_db=gamma_db)
    a, T, far = 1000.0, 64, [300.0, 3500.0]
    sway = np.where(np.arange(T) % 2 == 0, delta, -delta)
    xy = np.zeros((1, 3, T, 2))
    xy[0, 0, :, 0], xy[0, 1, :, 0], xy[0, 2] = -a + sway, a + sway, far
    xy = torch.tensor(xy, dtype=F64)
    decided = torch.tensor([[x, 0.0] for x in (-0.2 * delta, 0.0, 0.1 * delta, 0.2 * delta)], dtype=F64)
    for levels in [(4,), (32, 4), (16, 4)]:
        assert list(kernel_counts(xy, decided, s, levels)) == list(oracle_counts(xy, decided, s)) == [want] * 4
        assert native.LAST_WORK["sample_tests"] == 0, levels  # every block decided by its bounds
    close = []
    for e in (delta, -delta):
        uavs = np.array([[-a + e, 0.0], [a + e, 0.0], far])
        for d in map(np.array, directions):
            r = edge_along(d, 0.3 * a if d[0] else 4000.0, uavs, s)
            close += [r * (1.0 + off) * d for off in OFFSETS]
    pts = torch.tensor(np.array(close), dtype=F64)
    want_close = oracle_counts(xy, pts, s)
    assert want_close.min() < want_close.max()  # both sides of the edges
    for levels in [(4,), (32, 4), (16, 4)]:
        assert np.array_equal(kernel_counts(xy, pts, s, levels), want_close), levels
