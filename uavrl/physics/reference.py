"""Obviously correct (and slow) reference implementations the fast paths are checked against.

Written straight from the paper's definitions with numpy and plain Python loops; no shared code
with ``uavrl.physics.coverage`` beyond the UAV positions it is given.
"""

from __future__ import annotations

import itertools
import math

import numpy as np


def covered_mask(xy: np.ndarray, points: np.ndarray, radius_sq: float) -> np.ndarray:
    """(P, T): some UAV within R of the point. xy is (N, T, 2)."""
    d2 = ((points[:, None, None, :] - xy[None]) ** 2).sum(-1)  # (P, N, T)
    return (d2 <= radius_sq).any(1)


def longest_outage(seq: np.ndarray, wrap: bool) -> int:
    """Longest run of False in ``seq``; with ``wrap`` the sequence is a cycle."""
    if wrap:
        if not seq.any():
            return len(seq)
        k = int(np.argmax(seq))  # rotate so the cycle starts at a covered sample
        seq = np.concatenate((seq[k:], seq[:k]))
    return max((len(list(g)) for v, g in itertools.groupby(seq) if not v), default=0)


def outage_maps(xy: np.ndarray, points: np.ndarray, radius_sq: float, dt: float, wrap: bool):
    """P_c and T_max (s) per point for one design: xy (N, T, 2)."""
    cov = covered_mask(xy, points, radius_sq)
    pc = cov.mean(1)
    tmax = np.array([longest_outage(row, wrap) for row in cov]) * dt
    return pc, tmax


def outage_maps_numpy(xy: np.ndarray, points: np.ndarray, radius_sq: float, dt: float, wrap: bool, chunk: int = 1000):
    """The plain vectorised NumPy brute force (the baseline ``make bench`` measures).

    Every (point, UAV, sample) distance is computed; runs are read off the positions of covered
    samples. Must agree exactly with :func:`outage_maps` (checked in the tests).
    """
    N, T, _ = xy.shape
    cov = np.empty((points.shape[0], T), dtype=bool)
    px, py = points[:, :1], points[:, 1:]
    for t0 in range(0, T, chunk):
        hit = np.zeros((points.shape[0], min(chunk, T - t0)), dtype=bool)
        for i in range(N):
            seg = xy[i, t0 : t0 + chunk]
            hit |= (px - seg[:, 0]) ** 2 + (py - seg[:, 1]) ** 2 <= radius_sq  # (P, chunk)
        cov[:, t0 : t0 + chunk] = hit
    pc = cov.mean(1)
    seq = np.concatenate((cov, cov), 1) if wrap else cov
    P, L = seq.shape
    padded = np.ones((P, L + 2), dtype=bool)
    padded[:, 1:-1] = seq
    rows, cols = np.nonzero(padded)  # covered samples (and the two sentinels) per row, sorted
    gaps = np.diff(cols) - 1
    same = rows[1:] == rows[:-1]
    best = np.zeros(P, dtype=np.int64)
    np.maximum.at(best, rows[1:][same], gaps[same])
    return pc, np.minimum(best, T) * dt


def proximity_channels(xy: np.ndarray, k: int) -> list[list[int]]:
    """Per sample t of positions xy (N, T, 2), the channel labels (N,) of the partition into exactly
    ``k`` channels whose closest co-channel pair is farthest apart (squared distances; the first in
    lexicographic order of restricted-growth labellings among equals), by enumeration."""
    N, T, _ = xy.shape
    labellings = [
        lab
        for lab in itertools.product(range(k), repeat=N)
        if len(set(lab)) == k and all(lab[i] <= max(lab[:i], default=-1) + 1 for i in range(N))
    ]
    out = []
    for t in range(T):
        best, best_score = None, -math.inf
        for lab in labellings:
            score = math.inf
            for a in range(N):
                for b in range(a + 1, N):
                    if lab[a] == lab[b]:
                        dx, dy = xy[a, t, 0] - xy[b, t, 0], xy[a, t, 1] - xy[b, t, 1]
                        score = min(score, dx * dx + dy * dy)
            if best is None or score > best_score:
                best, best_score = lab, score
        out.append(list(best))
    return out


def sinr_covered_mask(
    xy: np.ndarray,
    points: np.ndarray,
    gamma0: float,
    H: float,
    gamma: float,
    radius_sq: float,
    channels: list[int] | list[list[int]],
) -> np.ndarray:
    """(P, T): SINR of the closest UAV (lowest index among equals) >= gamma, its own channel's other
    UAVs interfering; a UAV alone on its channel by the disk test d^2 <= R^2 (``radius_sq``). xy is (N, T, 2),
    written point by point and sample by sample, the interference summed in UAV order. ``channels``:
    each UAV's label, or per sample a list of them (:func:`proximity_channels`)."""
    N, T, _ = xy.shape
    per_sample = bool(channels) and isinstance(channels[0], (list, tuple))
    out = np.zeros((points.shape[0], T), dtype=bool)
    for p, (x, y) in enumerate(points):
        for t in range(T):
            ch = list(channels[t]) if per_sample else list(channels)
            d2 = [(x - xy[j, t, 0]) * (x - xy[j, t, 0]) + (y - xy[j, t, 1]) * (y - xy[j, t, 1]) for j in range(N)]
            s = min(range(N), key=lambda j: (d2[j], j))
            interference = 0.0
            for j in range(N):
                if j != s and ch[j] == ch[s]:
                    interference = interference + gamma0 / (H * H + d2[j])
            if ch.count(ch[s]) == 1:  # alone on its channel: the disk test
                out[p, t] = d2[s] <= radius_sq
            else:
                out[p, t] = gamma0 / (H * H + d2[s]) >= gamma * (1.0 + interference)
    return out
