"""Coverage with shared channels: the SINR of the serving UAV decides (``scenario.channels``).

A ground user is served by its closest UAV s (the paper's association; of UAVs at exactly the same
distance, the lowest index). With SNR_j = gamma_0 / (H^2 + d_j^2) (eq. 10: LoS, no fading) the UAVs
on the serving UAV's channel interfere:

    SINR = SNR_s / (1 + sum_{j != s, c_j = c_s} SNR_j)     (noise-normalised),

and the point is covered iff SINR >= gamma (``scenario.gamma_eff``: gamma, or gamma_K under
``scenario.threshold=rate``). Tested as SNR_s >= gamma (1 + I), the interference I summed in UAV
order; a point whose serving UAV is alone on its channel is tested as the disk model tests it,
d_s^2 <= R^2, so orthogonal channels give the disk model's maps bit for bit.

Channels by proximity (``scenario.assignment=proximity``, the paper's conclusion: UAVs that serve
the same region should not share a frequency): the K channels of ``scenario.channels`` (its number
of distinct labels) are given out anew at every sample, as the partition of the N UAVs into K
groups whose closest co-channel pair is farthest apart (max over partitions of the min over pairs
sharing a channel of their squared distance; ties: the first partition in restricted-growth order,
:func:`partitions`). :func:`proximity_labels` computes it, :func:`sample_mates` turns it into the
native kernel's per-sample masks.

:func:`sinr_covered` evaluates every (point, sample) exactly in float64 torch ops (any device),
in chunks of samples; :func:`sinr_outage_maps` turns that into P_c and T_max with the run
statistics of the disk path. The NumPy oracle is :func:`uavrl.physics.reference.sinr_covered_mask`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING
from uavrl.core.lazy import lazy_import
import uavrl.core.stop as stop
from uavrl.physics.outage import run_stats
from uavrl.physics.scenario import MAX_PROXIMITY_UAVS, Scenario  # noqa: F401 (MAX_PROXIMITY_UAVS: its former home)

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

CHUNK_ELEMENTS = 1 << 22
"""Point-UAV-samples per pass of :func:`sinr_covered` (B P N T_chunk): about 300 MB of float64 temporaries."""

MAP_ELEMENTS = 1 << 23
"""Point-samples per pass of :func:`sinr_outage_maps` (B P_chunk T): its run tables stay under ~200 MB."""


def partitions(n: int, k: int) -> list[str]:
    """Every partition of UAVs 0..n-1 into exactly ``k`` channels, as restricted-growth strings (the
    first UAV on channel 0, each new channel the next label), in lexicographic order: Stirling
    S(n, k) of them."""
    out: list[str] = []

    def grow(prefix: list[int], top: int) -> None:
        if len(prefix) == n:
            if top + 1 == k:
                out.append("".join(map(str, prefix)))
            return
        for c in range(min(top + 2, k)):
            grow([*prefix, c], max(top, c))

    if 1 <= k <= n:
        grow([0], 0)
    return out


def proximity_labels(uav_xy: Tensor, k: int) -> Tensor:
    """(B, N, T) int64 channel labels: at each sample the partition of the N UAVs into ``k`` channels
    whose closest co-channel pair is farthest apart (module docstring), from positions (B, N, T, 2) in m."""
    B, N, T, _ = uav_xy.shape
    dev = uav_xy.device
    parts = torch.tensor([[int(c) for c in p] for p in partitions(N, k)], dtype=torch.int64, device=dev)  # (M, N)
    if parts.shape[0] == 1:  # K = 1 or K = N: one partition
        return parts[0][None, :, None].expand(B, N, T).contiguous()
    ia, ib = torch.triu_indices(N, N, 1, device=dev)
    dx = uav_xy[:, ia, :, 0] - uav_xy[:, ib, :, 0]
    dy = uav_xy[:, ia, :, 1] - uav_xy[:, ib, :, 1]
    d2 = dx * dx + dy * dy  # (B, pairs, T)
    apart = parts[:, ia] != parts[:, ib]  # (M, pairs): pairs on different channels do not count
    M, pairs = apart.shape
    out = torch.empty(B, N, T, dtype=torch.int64, device=dev)
    step = max(1, CHUNK_ELEMENTS // max(1, B * M * pairs))
    for t0 in range(0, T, step):
        stop.check()
        chunk = d2[:, None, :, t0 : t0 + step]  # (B, 1, pairs, L)
        score = chunk.masked_fill(apart[None, :, :, None], torch.inf).amin(2)  # (B, M, L)
        best = score.argmax(1)  # the first of equal scores
        out[:, :, t0 : t0 + step] = parts[best].permute(0, 2, 1)
    return out


def sample_mates(labels: Tensor) -> Tensor:
    """(B, T, N) int64: per design, sample and UAV the bit mask of the other UAVs on its channel,
    from labels (B, N, T)."""
    N = labels.shape[1]
    lab = labels.permute(0, 2, 1)  # (B, T, N)
    out = torch.zeros_like(lab)
    for j in range(N):  # UAV j's bit for every UAV on its channel, itself left out (B T N per pass)
        same = lab == lab[:, :, j : j + 1]
        same[:, :, j] = False
        out += same.to(torch.int64) << j
    return out


def channel_labels(uav_xy: Tensor, scenario: Scenario) -> Tensor:
    """(B, N, T) or (1, N, 1) int64: the channel of every UAV at every sample (proximity), or the
    static labels of ``scenario.channels`` (each UAV its own where null)."""
    N = uav_xy.shape[1]
    if scenario.assignment == "proximity":
        return proximity_labels(uav_xy, scenario.n_channels)
    static = scenario.channels if scenario.channels is not None else range(N)
    return torch.tensor(list(static), dtype=torch.int64, device=uav_xy.device)[None, :, None]


def sinr_covered(uav_xy: Tensor, points: Tensor, scenario: Scenario, labels: Tensor | None = None) -> Tensor:
    """(B, P, T) bool: SINR >= gamma at each point and sample, from positions (B, N, T, 2) in m and
    ground points (P, 2) in m (see the module docstring for the rule and its ties). ``labels``:
    :func:`channel_labels` (computed where None)."""
    B, N, T, _ = uav_xy.shape
    P = points.shape[0]
    dev = uav_xy.device
    labels = channel_labels(uav_xy, scenario) if labels is None else labels
    px, py = points[:, 0].to(uav_xy)[None, :, None], points[:, 1].to(uav_xy)[None, :, None]  # (1, P, 1)
    g0, h2, gamma, r2 = scenario.gamma0, scenario.H * scenario.H, scenario.gamma_eff, scenario.coverage_radius_sq
    out = torch.empty(B, P, T, dtype=torch.bool, device=dev)
    step = max(1, CHUNK_ELEMENTS // max(1, B * P * N))
    for t0 in range(0, T, step):
        stop.check()
        xy = uav_xy[:, :, t0 : t0 + step]  # (B, N, L, 2)
        lab = labels[:, :, t0 : t0 + step] if labels.shape[2] > 1 else labels  # (B or 1, N, L or 1)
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
        chan = torch.zeros_like(serving)
        for j in range(N):  # the serving UAV's channel
            chan = torch.where(serving == j, lab[:, None, j], chan)
        interference = torch.zeros_like(best)
        sharing = torch.zeros_like(serving)  # the serving UAV's mates
        for j in range(N):
            same = (lab[:, None, j] == chan) & (serving != j)
            interference = interference + torch.where(same, g0 / (h2 + d2[j]), 0.0)
            sharing += same
        snr_s = g0 / (h2 + best)
        out[:, :, t0 : t0 + step] = torch.where(sharing == 0, best <= r2, snr_s >= gamma * (1.0 + interference))
    return out


def sinr_outage_maps(
    uav_xy: Tensor, points: Tensor, scenario: Scenario, dt: float, wrap: bool = False
) -> tuple[Tensor, Tensor]:
    """P_c (fraction) and T_max (s) per design and point (B, P) under the SINR rule, from positions
    (B, N, T, 2): the results of :func:`uavrl.physics.coverage.outage_maps` for shared channels."""
    B, _, T, _ = uav_xy.shape
    P = points.shape[0]
    pc = torch.empty(B, P, dtype=torch.float64, device=uav_xy.device)
    tmax = torch.empty_like(pc)
    span = max(1, MAP_ELEMENTS // max(1, B * T))  # points per pass: the (B, points, T) run tables stay bounded
    labels = channel_labels(uav_xy, scenario)
    for p0 in range(0, P, span):
        stop.check()
        cov = sinr_covered(uav_xy, points[p0 : p0 + span], scenario, labels)
        count, pre, suf, inner = run_stats(cov)
        if wrap:
            inner = torch.where(pre == T, inner, torch.maximum(inner, pre + suf))
        pc[:, p0 : p0 + span] = count.to(torch.float64) / T
        tmax[:, p0 : p0 + span] = inner.to(torch.float64) * dt
    return pc, tmax
