"""Coverage of eq. (9)-(10): per ground point, coverage probability P_c and longest outage T_max.

A user at horizontal distance d from the nearest UAV is covered iff SNR = gamma0/(H^2 + d^2) >= gamma,
i.e. iff d^2 <= R^2 with R = sqrt(gamma0/gamma - H^2) the coverage radius (m).

Users sit on the square grid linspace(-rho, rho, n)^2, kept where r <= rho (relative tolerance 1e-9,
so rim points stay). Time is sampled every ``dt`` seconds over the window:

* ``tau``: t = 0, dt, ..., tau - dt; outage runs are not wrapped (the paper's horizon).
* ``steady``: one whole period of the motion (``Curve.period``); runs wrap around its end.

P_c = covered samples / samples; T_max = longest run of consecutive outage samples x dt (s).
``outage_maps`` is the single hot path every caller (evaluate, env, search) goes through.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from uavrl.errors import check_choice, check_range
from uavrl.physics.trajectories import Curve

WINDOWS = ("tau", "steady")


@dataclass(frozen=True)
class CoverageSpec:
    """Resolution of the coverage maps: ``grid_n`` points a side, ``dt`` s between samples."""

    grid_n: int = 101
    dt: float = 0.1
    window: str = "tau"
    hole_threshold: float = 0.9

    def __post_init__(self) -> None:
        check_range("coverage.grid_n", self.grid_n, low=2, integer=True)
        check_range("coverage.dt", self.dt, low=0.0, low_open=True)
        check_choice("coverage.window", self.window, WINDOWS)
        check_range("coverage.hole_threshold", self.hole_threshold, low=0.0, high=1.0)


def user_grid(rho: float, n: int, dtype: torch.dtype = torch.float64) -> tuple[Tensor, Tensor]:
    """Ground points (P, 2) in m inside the disk of radius ``rho``, and the (n, n) mask they fill.

    The mask is indexed ``[iy, ix]`` (row = y), so ``map[mask] = values`` lays values out for imshow.
    """
    ax = torch.linspace(-rho, rho, n, dtype=torch.float64)
    yy, xx = torch.meshgrid(ax, ax, indexing="ij")
    mask = xx**2 + yy**2 <= (rho * (1.0 + 1e-9)) ** 2
    points = torch.stack((xx[mask], yy[mask]), dim=-1)
    return points.to(dtype), mask


def sample_times(curve: Curve, spec: CoverageSpec, dtype: torch.dtype = torch.float64) -> tuple[Tensor, bool]:
    """Sample times in s for the window, and whether outage runs wrap around the end."""
    length = curve.scenario.tau if spec.window == "tau" else curve.period
    n = max(1, math.ceil(length / spec.dt - 1e-9))
    return torch.arange(n, dtype=dtype) * spec.dt, spec.window == "steady"


def _run_stats(covered: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Per row of a (..., L) covered mask: covered count, outage prefix, outage suffix, longest outage run."""
    L = covered.shape[-1]
    idx = torch.arange(L, device=covered.device)
    last = torch.where(covered, idx, -1).cummax(dim=-1).values  # last covered index at or before
    run = idx - last  # outage run length ending at each sample (0 where covered)
    any_cov = covered.any(-1)
    pre = torch.where(any_cov, covered.to(torch.int8).argmax(-1), L)
    return covered.sum(-1), pre, run[..., -1], run.amax(-1)


def _combine_blocks(cnt: Tensor, pre: Tensor, suf: Tensor, inner: Tensor, lengths: Tensor, wrap: bool) -> tuple[Tensor, Tensor]:
    """Fold per-block run statistics (..., K) along time into covered counts and T_max in samples.

    A block is all outage when its prefix fills it. The outage run ending at block k is the suffix
    of the last block (<= k) that saw coverage, plus the lengths of the all-outage blocks after it.
    """
    K = cnt.shape[-1]
    k = torch.arange(K, device=cnt.device)
    all_out = pre == lengths
    ends = torch.cumsum(lengths, 0)  # sample index after each block
    brk = torch.where(all_out, -1, k).cummax(dim=-1).values  # last block with coverage, or -1
    brk_c = brk.clamp(min=0)
    run_end = torch.where(brk >= 0, suf.gather(-1, brk_c) + ends[k] - ends[brk_c], ends[k])
    run_into = torch.cat((torch.zeros_like(run_end[..., :1]), run_end[..., :-1]), dim=-1)
    best = torch.maximum(inner, run_into + pre).amax(-1)
    total = int(ends[-1])
    if wrap:
        seen = brk[..., -1] >= 0
        first = torch.where(all_out, K, k).amin(-1).clamp(max=K - 1)  # first block with coverage
        starts = ends - lengths
        lead = starts[first] + pre.gather(-1, first[..., None]).squeeze(-1)
        best = torch.where(seen, torch.maximum(best, lead + run_end[..., -1]), torch.full_like(best, total))
    return cnt.sum(-1), best


def block_length(dt: float, T: int) -> int:
    """Samples per coarse block: about 5 s of flight, between 4 and 64 samples, at most T.

    Chosen by measurement (``make bench``): shorter blocks leave fewer undecided triples but cost
    more bound tests; at (grid 101, dt 0.1 s) 50-64 samples were fastest.
    """
    return int(min(T, max(4, min(64, round(5.0 / dt)))))


def outage_maps(
    uav_xy: Tensor, points: Tensor, radius_sq: float, dt: float, wrap: bool = False, block: int | None = None
) -> tuple[Tensor, Tensor]:
    """P_c (fraction) and T_max (s) per design and point from UAV positions.

    Exact at the sample level, but fast: time is cut into blocks of ``block`` samples. Per UAV and
    block, every sampled position lies within ``r`` of the block's centre C, so a point with
    |p - C| + r <= R is covered throughout the block and one with |p - C| - r > R is never covered
    by that UAV in it. Only (point, UAV, block) triples left undecided are sampled one by one, with
    the same test d^2 <= R^2 as the brute force.

    Args:
        uav_xy: (B, N, T, 2) UAV positions in m at the T sample times.
        points: (P, 2) ground points in m.
        radius_sq: coverage radius squared R^2 in m^2.
        dt: time between samples in s.
        wrap: outage runs wrap from the last sample to the first (a steady periodic window).
        block: samples per block (default: :func:`block_length`).

    Returns:
        pc (B, P) in [0, 1] and tmax (B, P) in s, with tmax <= T dt.
    """
    B, N, T, _ = uav_xy.shape
    dev = uav_xy.device
    L = block or block_length(dt, T)
    K, tail = divmod(T, L)
    lengths = torch.full((K + (tail > 0),), L, dtype=torch.int64, device=dev)
    if tail:
        lengths[-1] = tail
    points = points.to(uav_xy)
    per_design = points.shape[0] * N * (K + 1)
    chunk = max(1, (1 << 23) // per_design)
    pcs, tms = [], []
    for b0 in range(0, B, chunk):
        xy = uav_xy[b0 : b0 + chunk]
        stats = [_blocks(xy[:, :, : K * L].reshape(xy.shape[0], N, K, L, 2), points, radius_sq)] if K else []
        if tail:
            stats.append(_run_stats(_covered_dense(xy[:, :, K * L :], points, radius_sq))[:4])
            stats[-1] = tuple(s[..., None] for s in stats[-1])
        cnt, pre, suf, inner = (torch.cat(parts, dim=-1) for parts in zip(*stats))
        count, best = _combine_blocks(cnt, pre, suf, inner, lengths, wrap)
        pcs.append(count.to(torch.float64) / T)
        tms.append(best.to(torch.float64) * dt)
    return torch.cat(pcs), torch.cat(tms)


def _covered_dense(xy: Tensor, points: Tensor, radius_sq: float) -> Tensor:
    """(B, P, T) covered mask by brute force from (B, N, T, 2) positions."""
    d2 = ((points[None, :, None, None, :] - xy[:, None]) ** 2).sum(-1)  # (B, P, N, T)
    return (d2 <= radius_sq).any(2)


def _blocks(xy: Tensor, points: Tensor, radius_sq: float) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Run statistics (B, P, K) of each block from positions (B, N, K, L, 2)."""
    Bc, N, K, L, _ = xy.shape
    P = points.shape[0]
    lo, hi = xy.amin(3), xy.amax(3)
    centre = 0.5 * (lo + hi)  # (B, N, K, 2)
    reach = ((xy - centre[:, :, :, None]) ** 2).sum(-1).amax(-1).sqrt()  # (B, N, K)
    R = radius_sq**0.5
    # The bounds are tested in float32 with a slack far above its rounding (~1 m^2 on d^2 ~ 1e7 m^2),
    # so rounding never decides a triple; undecided triples are sampled exactly in float64.
    slack = 1e-4 * R
    inner_r2 = torch.where(R - reach - slack > 0, (R - reach - slack) ** 2, -1.0).float()
    outer_r2 = ((R + reach + slack) ** 2).float()
    c32, p32 = centre.float(), points.float()
    d2 = ((p32[None, :, None, None, :] - c32[:, None]) ** 2).sum(-1)  # (B, P, N, K)
    full = (d2 <= inner_r2[:, None]).any(2)  # (B, P, K)
    far = d2 > outer_r2[:, None]
    none = far.all(2)
    L_t = torch.full_like(full, L, dtype=torch.int64)
    zero = torch.zeros_like(L_t)
    cnt = torch.where(full, L_t, zero)
    pre = torch.where(full, zero, L_t)
    suf, inner = pre.clone(), pre.clone()
    mixed = ~full & ~none
    mb, mp, mk = torch.nonzero(mixed, as_tuple=True)
    if mb.numel():
        # undecided (design, point, UAV, block) triples inside mixed blocks
        und = ~far[mb, mp, :, mk]  # (M, N)
        row, ui = torch.nonzero(und, as_tuple=True)
        seg = xy[mb[row], ui, mk[row]]  # (Q, L, 2)
        d2f = ((seg - points[mp[row]][:, None, :]) ** 2).sum(-1)
        hit = (d2f <= radius_sq).to(torch.int8)
        cov = torch.zeros(mb.numel(), L, dtype=torch.int8, device=xy.device).index_add_(0, row, hit) > 0
        c, p_, s_, i_ = _run_stats(cov)
        cnt[mb, mp, mk], pre[mb, mp, mk], suf[mb, mp, mk], inner[mb, mp, mk] = c, p_, s_, i_
    return cnt, pre, suf, inner


@dataclass
class CoverageResult:
    """Maps over the grid's points and their summaries; all tensors have a leading batch dim B."""

    pc: Tensor  # (B, P) coverage probability
    tmax: Tensor  # (B, P) longest outage in s
    mask: Tensor  # (n, n) which grid cells hold a point
    points: Tensor  # (P, 2) in m
    hole_threshold: float

    @property
    def tmax_worst(self) -> Tensor:
        """Worst T_max over the cell in s, (B,)."""
        return self.tmax.amax(-1)

    @property
    def coverage_min(self) -> Tensor:
        return self.pc.amin(-1)

    @property
    def coverage_mean(self) -> Tensor:
        return self.pc.mean(-1)

    @property
    def hole_fraction(self) -> Tensor:
        """Fraction of points with P_c below the hole threshold, (B,)."""
        return (self.pc < self.hole_threshold).to(torch.float64).mean(-1)

    def as_grid(self, values: Tensor) -> Tensor:
        """Lay (B, P) point values onto (B, n, n) maps, NaN outside the disk."""
        out = torch.full((values.shape[0], *self.mask.shape), float("nan"), dtype=torch.float64)
        out[:, self.mask] = values.detach().to("cpu", torch.float64)
        return out


def coverage(curve: Curve, params: Tensor, spec: CoverageSpec, device: str | torch.device = "cpu") -> CoverageResult:
    """Coverage maps for each design row of ``params`` (B, 2) at the resolution ``spec``."""
    s = curve.scenario
    points, mask = user_grid(s.rho, spec.grid_n)
    t, wrap = sample_times(curve, spec)
    params = torch.as_tensor(params, dtype=torch.float64)
    xy = curve.positions(params.to(device), t.to(device))
    pc, tmax = outage_maps(xy, points.to(device), s.coverage_radius_sq, spec.dt, wrap)
    return CoverageResult(pc.cpu(), tmax.cpu(), mask, points, spec.hole_threshold)
