"""Coverage with shared channels: the SINR of the serving UAV decides (``scenario.channels``).

A ground user is served by its closest UAV s (the paper's association; of UAVs at exactly the same
distance, the lowest index). With SNR_j = gamma_0 / (H^2 + d_j^2) (eq. 10: LoS, no fading) the UAVs
on the serving UAV's channel interfere:

    SINR = SNR_s / (1 + sum_{j != s, c_j = c_s} SNR_j)     (noise-normalised),

and the point is covered iff SINR >= gamma (``scenario.gamma_eff``: gamma, or gamma_K under
``scenario.threshold=rate``). Tested as SNR_s >= gamma (1 + I), the interference I summed in UAV
order; a point whose serving UAV is alone on its channel is tested as the disk model tests it,
d_s^2 <= R^2, so orthogonal channels give the disk model's maps bit for bit.

:func:`sinr_covered` evaluates every (point, sample) exactly in float64 torch ops (any device),
in chunks of samples; :func:`sinr_outage_maps` turns that into P_c and T_max with the run
statistics of the disk path. The NumPy oracle is :func:`uavrl.physics.reference.sinr_covered_mask`.
"""

from __future__ import annotations

import torch
from torch import Tensor

from uavrl.physics.scenario import Scenario

CHUNK_ELEMENTS = 1 << 22
"""Point-UAV-samples per pass of :func:`sinr_covered` (B P N T_chunk): about 300 MB of float64 temporaries."""

MAP_ELEMENTS = 1 << 23
"""Point-samples per pass of :func:`sinr_outage_maps` (B P_chunk T): its run tables stay under ~200 MB."""


def sinr_covered(uav_xy: Tensor, points: Tensor, scenario: Scenario) -> Tensor:
    """(B, P, T) bool: SINR >= gamma at each point and sample, from positions (B, N, T, 2) in m and
    ground points (P, 2) in m (see the module docstring for the rule and its ties)."""
    B, N, T, _ = uav_xy.shape
    P = points.shape[0]
    dev = uav_xy.device
    channels = torch.tensor(scenario.channels if scenario.channels is not None else range(N), device=dev)
    px, py = points[:, 0].to(uav_xy)[None, :, None], points[:, 1].to(uav_xy)[None, :, None]  # (1, P, 1)
    g0, h2, gamma, r2 = scenario.gamma0, scenario.H * scenario.H, scenario.gamma_eff, scenario.coverage_radius_sq
    lonely = torch.tensor([int((channels == channels[j]).sum()) == 1 for j in range(N)], device=dev)
    out = torch.empty(B, P, T, dtype=torch.bool, device=dev)
    step = max(1, CHUNK_ELEMENTS // max(1, B * P * N))
    for t0 in range(0, T, step):
        xy = uav_xy[:, :, t0 : t0 + step]  # (B, N, L, 2)
        d2 = []
        for j in range(N):
            dx = px - xy[:, j, None, :, 0]
            dy = py - xy[:, j, None, :, 1]
            d2.append(dx * dx + dy * dy)  # (B, P, L)
        best, serving = d2[0], torch.zeros_like(d2[0], dtype=torch.long)
        for j in range(1, N):  # the closest UAV; the lowest index among equals
            closer = d2[j] < best
            best = torch.where(closer, d2[j], best)
            serving = torch.where(closer, j, serving)
        chan = channels[serving]
        interference = torch.zeros_like(best)
        for j in range(N):
            same = (channels[j] == chan) & (serving != j)
            interference = interference + torch.where(same, g0 / (h2 + d2[j]), 0.0)
        snr_s = g0 / (h2 + best)
        alone = lonely[serving]
        out[:, :, t0 : t0 + step] = torch.where(alone, best <= r2, snr_s >= gamma * (1.0 + interference))
    return out


def sinr_outage_maps(uav_xy: Tensor, points: Tensor, scenario: Scenario, dt: float,
                     wrap: bool = False) -> tuple[Tensor, Tensor]:
    """P_c (fraction) and T_max (s) per design and point (B, P) under the SINR rule, from positions
    (B, N, T, 2): the results of :func:`uavrl.physics.coverage.outage_maps` for shared channels."""
    from uavrl.physics.coverage import _run_stats

    B, _, T, _ = uav_xy.shape
    P = points.shape[0]
    pc = torch.empty(B, P, dtype=torch.float64, device=uav_xy.device)
    tmax = torch.empty_like(pc)
    span = max(1, MAP_ELEMENTS // max(1, B * T))  # points per pass: the (B, points, T) run tables stay bounded
    for p0 in range(0, P, span):
        cov = sinr_covered(uav_xy, points[p0 : p0 + span], scenario)
        count, pre, suf, inner = _run_stats(cov)
        if wrap:
            inner = torch.where(pre == T, inner, torch.maximum(inner, pre + suf))
        pc[:, p0 : p0 + span] = count.to(torch.float64) / T
        tmax[:, p0 : p0 + span] = inner.to(torch.float64) * dt
    return pc, tmax
