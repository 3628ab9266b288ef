"""Obviously correct (and slow) reference implementations the fast paths are checked against.

Written straight from the paper's definitions with numpy and plain Python loops; no shared code
with ``uavrl.physics.coverage`` beyond the UAV positions it is given.
"""

from __future__ import annotations

import itertools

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
