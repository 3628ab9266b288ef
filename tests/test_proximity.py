"""Channels by proximity (scenario.assignment=proximity, the paper's conclusion): at each sample the
K channels go to the partition whose closest co-channel UAVs are farthest apart. Checked on a
hand-computed geometry, against the NumPy oracle (enumeration, written sample by sample) on both
backends, and for the cases that reduce to static channels."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uavrl.core.errors import ConfigError
from uavrl.physics import CoverageSpec, Scenario, evaluate_designs, make_curve, native, reference, user_grid
from uavrl.physics.interference import partitions, proximity_labels, sample_mates, sinr_covered, sinr_outage_maps

F64 = torch.float64


def test_the_closest_pair_is_split_by_hand():
    # A = (0, 0), B = (100, 0), C = (5000, 0) on K = 2 channels. Partitions 001 (A, B share: the
    # closest co-channel pair at 100 m), 010 (A, C: 5000 m), 011 (B, C: 4900 m): 010 wins.
    # At the second sample B moves to (10000, 0): 001 (A, B: 10 km) beats 010 (A, C: 5 km).
    xy = torch.tensor(
        [[[[0.0, 0.0], [0.0, 0.0]], [[100.0, 0.0], [10000.0, 0.0]], [[5000.0, 0.0], [5000.0, 0.0]]]], dtype=F64
    )  # (1, 3, 2, 2)
    got = proximity_labels(xy, 2)
    assert got[0].T.tolist() == [[0, 1, 0], [0, 0, 1]]
    assert reference.proximity_channels(xy[0].numpy(), 2) == [[0, 1, 0], [0, 0, 1]]
    # the per-sample masks: at sample 0 UAVs 0 and 2 are mates, 1 alone; at sample 1, 0 and 1
    assert sample_mates(got)[0].tolist() == [[0b100, 0, 0b001], [0b010, 0b001, 0]]


def test_equal_scores_take_the_first_partition():
    # four UAVs on a square of side 1000 m, K = 2: 0011 (pairs 01 and 23, sides), 0101 (02, 13:
    # diagonals, 1414 m), 0110 (03, 12: sides) - the diagonals win; with every UAV on one point
    # all partitions score 0 and the first (0001) is taken
    sq = torch.tensor([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0], [0.0, 1000.0]], dtype=F64)
    xy = torch.stack([sq, torch.zeros(4, 2, dtype=F64)], dim=1)[None]  # (1, 4, 2, 2)
    assert partitions(4, 2)[:3] == ["0001", "0010", "0011"]
    assert proximity_labels(xy, 2)[0].T.tolist() == [[0, 1, 0, 1], [0, 0, 0, 1]]
    assert reference.proximity_channels(xy[0].numpy(), 2) == [[0, 1, 0, 1], [0, 0, 0, 1]]


def oracle_mask(xy: torch.Tensor, pts: torch.Tensor, s: Scenario) -> np.ndarray:
    per_sample = reference.proximity_channels(xy[0].numpy(), s.n_channels)
    return reference.sinr_covered_mask(
        xy[0].numpy(), pts.numpy(), s.gamma0, s.H, s.gamma_eff, s.coverage_radius_sq, per_sample
    )


def paths(s: Scenario, T: int = 120, dt: float = 8.0) -> list[torch.Tensor]:
    """The paper's families and a random walk with a pause (jumps, standing still)."""
    g = torch.Generator().manual_seed(s.n_channels)
    walk = torch.cumsum(torch.randn(1, s.N, T, 2, generator=g, dtype=F64) * 300, dim=2)
    walk[:, :, 40:60] = walk[:, :, 40:41]
    t = torch.arange(T, dtype=F64) * dt
    return [make_curve(n, s).positions(make_curve(n, s).default_design(), t) for n in ("spiral", "oval")] + [walk]


@pytest.mark.parametrize("channels", [(0, 0, 1, 1, 1), (0, 1, 2, 0, 1), (0, 1, 2, 3, 3)])
@pytest.mark.parametrize("threshold", ["snr", "rate"])
def test_the_torch_path_equals_the_oracle(channels, threshold):
    s = Scenario(channels=channels, threshold=threshold, assignment="proximity")
    pts, _ = user_grid(s.rho, 9)
    for xy in paths(s, T=40, dt=25.0):
        assert np.array_equal(sinr_covered(xy, pts, s)[0].numpy(), oracle_mask(xy, pts, s))


@pytest.mark.skipif(not native.available(), reason="no C compiler")
@pytest.mark.parametrize("channels", [(0, 0, 1, 1, 1), (0, 1, 2, 0, 1)])
def test_the_native_kernel_equals_the_oracle_on_every_block_chain(channels):
    # the per-sample channels bound a block under any assignment: no level chain may change a sample
    s = Scenario(channels=channels, assignment="proximity")
    pts, _ = user_grid(s.rho, 9)
    for xy in paths(s):
        mates = sample_mates(proximity_labels(xy, s.n_channels))
        cov = oracle_mask(xy, pts, s)
        for wrap in (False, True):
            ref_tm = np.array([reference.longest_outage(row, wrap) for row in cov])
            for levels in [(1,), (7,), (64, 16, 4), (40, 8), (60, 12, 3, 1)]:
                rule = native.Sinr(s.gamma0, s.H * s.H, s.gamma_eff, channels, mates)
                count, longest = native.outage_counts(xy, pts, s.coverage_radius_sq, wrap, levels, 1, rule)
                assert np.array_equal(count[0].numpy(), cov.sum(1)) and np.array_equal(longest[0].numpy(), ref_tm)


@pytest.mark.skipif(not native.available(), reason="no C compiler")
def test_both_backends_agree_through_the_evaluator_and_reduce_to_static_channels():
    spec = {"grid_n": 15, "dt": 5.0}
    for name in ("spiral", "oval"):
        prox = Scenario(channels=(0, 1, 0, 1, 1), assignment="proximity")
        c = make_curve(name, prox)
        a = evaluate_designs(c, c.default_design(), spec=CoverageSpec(**spec, backend="native"))
        b = evaluate_designs(c, c.default_design(), spec=CoverageSpec(**spec, backend="torch"))
        assert torch.equal(a.cov.pc, b.cov.pc) and torch.equal(a.cov.tmax, b.cov.tmax)
        # K = 1 (one partition: full reuse) and K = N (orthogonal) are the static cases bit for bit
        for channels in ((0, 0, 0, 0, 0), (4, 3, 2, 1, 0)):
            p = evaluate_designs(
                make_curve(name, Scenario(channels=channels, assignment="proximity")),
                c.default_design(),
                spec=CoverageSpec(**spec),
            )
            q = evaluate_designs(
                make_curve(name, Scenario(channels=channels)), c.default_design(), spec=CoverageSpec(**spec)
            )
            assert torch.equal(p.cov.pc, q.cov.pc) and torch.equal(p.cov.tmax, q.cov.tmax)


def test_proximity_equals_static_channels_at_the_samples_where_it_picks_their_partition():
    # on the paper's oval (five UAVs evenly spread on one path) the proximity maps differ from the
    # static round robin 01011 only where the partition differs: at samples where it picks 01011's
    # labels exactly, the covered points agree
    s = Scenario(channels=(0, 1, 0, 1, 1), assignment="proximity")
    c = make_curve("oval", s)
    xy = c.positions(c.default_design(), torch.arange(60, dtype=F64) * 17.0)
    pts, _ = user_grid(s.rho, 11)
    labels = proximity_labels(xy, 2)
    same = (labels[0] == torch.tensor([0, 1, 0, 1, 1])[:, None]).all(0)  # (T,)
    prox = sinr_covered(xy, pts, s)[0]
    static = sinr_covered(xy, pts, Scenario(channels=(0, 1, 0, 1, 1)))[0]
    assert same.any() and (~same).any()
    assert torch.equal(prox[:, same], static[:, same]) and not torch.equal(prox, static)


def test_maps_of_the_torch_path_over_point_chunks_are_the_same():
    # sinr_outage_maps splits the points; labels are computed once per call, not per chunk
    import uavrl.physics.interference as itf

    s = Scenario(channels=(0, 0, 1, 1, 2), assignment="proximity")
    c = make_curve("spiral", s)
    xy = c.positions(c.default_design(), torch.arange(80, dtype=F64) * 12.5)
    pts, _ = user_grid(s.rho, 11)
    whole = sinr_outage_maps(xy, pts, s, 12.5, True)
    old = itf.MAP_ELEMENTS
    try:
        itf.MAP_ELEMENTS = 80 * 7  # 7 points per pass
        split = sinr_outage_maps(xy, pts, s, 12.5, True)
    finally:
        itf.MAP_ELEMENTS = old
    assert torch.equal(whole[0], split[0]) and torch.equal(whole[1], split[1])


def test_bad_proximity_settings_give_one_line():
    with pytest.raises(
        ConfigError, match="scenario.assignment=proximity gives out the K channels of scenario.channels"
    ):
        Scenario(assignment="proximity")
    with pytest.raises(ConfigError, match=r"scenario.assignment=proximity with scenario.N=9: allowed fleets of 1 .. 8"):
        Scenario(N=9, channels=(0,) * 9, assignment="proximity")
    with pytest.raises(
        ConfigError, match="scenario.assignment='nearest' is not a known option: allowed static, proximity"
    ):
        Scenario(channels=(0, 0, 0, 0, 0), assignment="nearest")


def test_block_mates_are_the_union_and_intersection_over_each_block():
    # three UAVs over 5 samples, blocks of 4 and 2 (the last ones partial): masks of UAV 0's mates
    # 0b010, 0b010, 0b110, 0b000, 0b100 -> union 0b010 | 0b110 | 0b100, intersection 0b010 | 0 | 0b100;
    # the kernel's layout: per level, UAV, union / intersection, blocks padded to 8 with zeros
    m = torch.zeros(1, 5, 3, dtype=torch.int64)
    m[0, :, 0] = torch.tensor([0b010, 0b010, 0b110, 0b000, 0b100])
    m[0, :, 2] = 0b001
    kpad = torch.tensor([8, 8])
    got, first = native.mate_table(m, (4, 2), kpad)
    assert first.tolist() == [0, 48, 96]  # 3 UAVs x 2 masks x 8 padded blocks per level
    lv = got[0].reshape(2, 3, 2, 8)  # (level, UAV, union / intersection, block)
    assert lv[0, 0, :, :2].tolist() == [[0b110, 0b100], [0b000, 0b100]]  # level of 4
    assert lv[1, 0, :, :3].tolist() == [[0b010, 0b110, 0b100], [0b010, 0b000, 0b100]]  # level of 2
    assert (lv[:, 1] == 0).all() and (lv[0, 2, :, :2] == 1).all() and (lv[1, 2, :, :3] == 1).all()
    assert (lv[0, :, :, 2:] == 0).all() and (lv[1, :, :, 3:] == 0).all()  # the padding


@pytest.mark.parametrize("N,k", [(5, 2), (4, 2), (6, 3), (8, 4), (3, 3), (2, 1)])
def test_the_kernels_channels_by_proximity_are_the_torch_paths(N, k):
    # native.proximity_mates (C) against proximity_labels + sample_mates (torch) on random flights
    # with UAVs that meet (equal scores: the first partition) and coincide; a position that is not
    # finite leaves it to the torch path (None)
    g = torch.Generator().manual_seed(N * 10 + k)
    xy = torch.cumsum(torch.randn(2, N, 300, 2, generator=g, dtype=F64) * 40.0, dim=2)
    xy[:, :, ::7] = torch.round(xy[:, :, ::7] / 500.0) * 500.0  # some samples on a 500 m lattice: ties
    xy[0, 1, 5] = xy[0, 0, 5]  # two UAVs at one point
    want = sample_mates(proximity_labels(xy, k))
    got = native.proximity_mates(xy, k, threads=2)
    assert torch.equal(got, want)
    xy[1, 0, 3, 1] = float("nan")
    assert native.proximity_mates(xy, k) is None


def test_the_kernels_channels_by_proximity_stop_at_a_request():
    # a stop requested (uavrl.core.stop) before the call ends it at its first read of the kernel's flag
    # with the stop's Interrupted; cleared, the next call gives the masks of one never stopped
    import signal

    from uavrl.core import stop

    g = torch.Generator().manual_seed(1)
    xy = torch.cumsum(torch.randn(1, 5, 200, 2, generator=g, dtype=F64) * 40.0, dim=2)
    want = native.proximity_mates(xy, 2)
    stop.request(signal.SIGTERM)
    try:
        with pytest.raises(stop.Interrupted):
            native.proximity_mates(xy, 2)
    finally:
        stop.clear()
    assert torch.equal(native.proximity_mates(xy, 2), want)
