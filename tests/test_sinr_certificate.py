"""The grid-free certificate on shared channels (uavrl.physics.certificate.sinr_static_cover): a rigid
rotation's SINR map turns with it, so one instant decides; squares bound the nearest UAV's SINR."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from uavrl.physics import Scenario, make_curve
from uavrl.physics.certificate import certify, sinr_static_cover, static_cover
from uavrl.physics.reference import sinr_covered_mask

RHO, H, GAMMA0 = 4000.0, 100.0, 1e7  # Table 1: gamma0 = 70 dB


def _disk_points(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` points uniform over the cell and n/10 on its rim (m)."""
    r = RHO * np.sqrt(rng.uniform(0, 1, n))
    a = rng.uniform(0, 2 * math.pi, n)
    rim = rng.uniform(0, 2 * math.pi, n // 10)
    return np.concatenate([np.stack([r * np.cos(a), r * np.sin(a)], 1), RHO * np.stack([np.cos(rim), np.sin(rim)], 1)])


def _covered(xy: np.ndarray, labels: list[int], gamma: float, points: np.ndarray) -> np.ndarray:
    """The NumPy oracle's answer at one instant (interference module's rule, point by point)."""
    return sinr_covered_mask(xy[:, None, :], points, GAMMA0, H, gamma, GAMMA0 / gamma - H * H, labels)[:, 0]


def _shared_formation(rng: np.random.Generator) -> tuple[np.ndarray, list[int]]:
    """2-5 UAVs at random points of the cell (m) on 1..N-1 channels, round robin."""
    n = int(rng.integers(2, 6))
    k = int(rng.integers(1, n))
    r = rng.uniform(0.0, RHO, n)
    a = rng.uniform(0.0, 2 * math.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a)], 1), [i % k for i in range(n)]


def test_a_certified_rigid_formation_on_shared_channels_has_no_hole_and_an_uncertified_one_shows_its_witness():
    """80 random formations of 2-5 UAVs on 1..N-1 channels (round robin), thresholds -12 to 0 dB: every
    certified one is covered at 2200 random points of the cell and its rim by the oracle; every one left
    uncertified with a negative slack has a hole at its witness (the oracle says so). Both happen."""
    rng = np.random.default_rng(7)
    seen = {"certified": 0, "hole": 0}
    for _ in range(80):
        xy, labels = _shared_formation(rng)
        gamma = 10.0 ** (rng.uniform(-12.0, 0.0) / 10.0)
        cert = sinr_static_cover(xy, labels, GAMMA0, gamma, H, RHO)
        if cert.covered:
            seen["certified"] += 1
            assert cert.slack_db >= 0.0
            assert _covered(xy, labels, gamma, _disk_points(rng, 2000)).all()
        elif cert.slack_db < 0.0:
            seen["hole"] += 1
            assert not _covered(xy, labels, gamma, np.array([cert.witness]))[0]
    assert seen["certified"] >= 5 and seen["hole"] >= 5, seen


def test_on_channels_of_their_own_the_squares_agree_with_the_exact_cover():
    """Every UAV alone on its channel: no interference, so the squares decide d_min <= R, and agree with
    the exact covering radius wherever its slack is not within what the finest squares resolve."""
    rng = np.random.default_rng(3)
    agree = 0
    for _ in range(40):
        n = int(rng.integers(3, 8))
        r = rng.uniform(0.0, RHO, n)
        a = rng.uniform(0.0, 2 * math.pi, n)
        xy = np.stack([r * np.cos(a), r * np.sin(a)], 1)
        R = rng.uniform(1500.0, 4000.0)
        exact = static_cover(xy, R, RHO)
        if abs(exact.slack_m) < 1.0:
            continue
        got = sinr_static_cover(xy, list(range(n)), GAMMA0, GAMMA0 / (R * R + H * H), H, RHO)
        assert got.covered == exact.covered
        agree += 1
    assert agree >= 30


def test_certify_reads_a_rigid_ring_on_one_channel_and_nothing_it_cannot_decide():
    """Two UAVs on one channel at a rate of 0.4 bit/s/Hz (gamma_1 = 2^0.4 - 1): a ring of radius 1000 m
    turning rigidly is certified (its slack in dB, none in m); rings at their own speeds or channels
    given out by proximity get no certificate (their SINR map changes as they turn)."""
    s = Scenario(N=2, gamma_db=10 * math.log10(2**0.8 - 1), threshold="rate", channels=(0, 0))
    cert = certify(make_curve("formation", s), torch.tensor([[1000.0, 1.0, 600.0]], dtype=torch.float64))
    assert cert is not None and cert.covered and cert.kind == "rigid rotation, SINR"
    j = cert.to_json()
    assert j["slack_m"] is None and j["slack_db"] == pytest.approx(cert.slack_db) and j["slack_db"] > 0
    rings = make_curve("formation", s, per_uav=["r", "turns", "theta"])
    assert certify(rings, torch.tensor([[300.0, 1000.0, 2.0, 1.0, 0.0, 3.0, 600.0]], dtype=torch.float64)) is None
    near = Scenario(N=3, gamma_db=0.1, channels=(0, 0, 1), assignment="proximity")
    assert certify(make_curve("formation", near), torch.tensor([[1000.0, 1.0, 600.0]], dtype=torch.float64)) is None


def _ratio(xy: np.ndarray, labels: list[int], points: np.ndarray) -> np.ndarray:
    """SNR of the nearest UAV over (1 + its co-channel UAVs' SNR) at ``points``, written out here."""
    d2 = ((points[:, None, :] - xy[None, :, :]) ** 2).sum(-1)
    s = np.argmin(d2, 1)
    snr = GAMMA0 / (H * H + d2)
    lab = np.asarray(labels)
    same = lab[None, :] == lab[s][:, None]
    same[np.arange(len(points)), s] = False
    return snr[np.arange(len(points)), s] / (1.0 + (snr * same).sum(1))


def test_a_threshold_a_hair_above_what_a_sampled_point_reaches_is_never_certified():
    """For 40 random formations on shared channels, the least SINR over 20 000 sampled points of the
    cell sets a threshold 0.1 % above it: some point then has a hole, so no certificate may be given
    (a bound that reads the server at its nearest instead of its farthest distance does give some)."""
    rng = np.random.default_rng(11)
    for _ in range(40):
        xy, labels = _shared_formation(rng)
        pts = _disk_points(rng, 20000)
        worst = float(_ratio(xy, labels, pts).min())
        assert not sinr_static_cover(xy, labels, GAMMA0, worst * 1.001, H, RHO).covered
        assert not _covered(xy, labels, worst * 1.001, pts).all()  # the oracle sees that hole too


def test_four_uavs_on_one_channel_turning_rigidly_are_certified_as_docs_planning_md_states():
    """docs/planning.md: at 0.4 bit/s/Hz on one channel, one UAV at 0.35 rho and three at 0.5 rho (the
    rings' construction, one lap per period each: a rigid rotation) cover the cell at every instant,
    certified with 0.002 dB of slack (0.00298 dB, rounded down), at 103.94 W. The slack is a lower
    bound on the least SINR margin over the cell: never above what 20 000 sampled points read."""
    from uavrl.physics import CoverageSpec, evaluate_designs

    s = Scenario(N=4, gamma_db=10 * math.log10(2 ** (0.4 * 4) - 1), threshold="rate", channels=(0, 0, 0, 0))
    curve = make_curve("formation", s, per_uav=["r", "turns", "theta"])
    theta = [0.0, math.pi / 3, math.pi, 5 * math.pi / 3]
    d = torch.tensor(
        [[1400.0, 2000.0, 2000.0, 2000.0, 1.0, 1.0, 1.0, 1.0, *theta, 2 * math.pi * 2000.0 / 30.0]], dtype=torch.float64
    )
    cert = certify(curve, d)
    assert cert.covered and cert.kind == "rigid rotation, SINR"
    assert cert.slack_db == pytest.approx(0.0029753, abs=1e-6)
    ev = evaluate_designs(curve, d, spec=CoverageSpec(grid_n=41, dt=0.5))
    assert float(ev.summary(0)["tmax_worst_s"]) == 0.0
    assert float(ev.summary(0)["avg_power_w"]) == pytest.approx(103.941723, abs=1e-6)
    xy = curve.circling(d)[0].numpy()
    pts = _disk_points(np.random.default_rng(5), 20000)
    assert cert.slack_db <= 10 * math.log10(float(_ratio(xy, [0, 0, 0, 0], pts).min()) / s.gamma_eff)
