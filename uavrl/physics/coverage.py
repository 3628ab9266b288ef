"""Coverage of eq. (9)-(10): per ground point, coverage probability P_c and longest outage T_max.

A user at horizontal distance d from the nearest UAV is covered iff SNR = gamma0/(H^2 + d^2) >= gamma,
i.e. iff d^2 <= R^2 with R = sqrt(gamma0/gamma - H^2) the coverage radius (m).

Users sit on the square grid linspace(-rho, rho, n)^2, kept where r <= rho (relative tolerance 1e-9,
so rim points stay). Time is sampled every ``dt`` seconds over the window:

* ``horizon``: t = 0, dt, ..., horizon - dt with ``coverage.horizon`` (default 1000 s, the paper's
  tau of Table 1); outage runs are not wrapped. The same span for every design, whatever its
  period: a design with tau = 400 s is judged over the same 1000 s as one with tau = 1000 s.
* ``steady``: one whole period of each design's motion (``Curve.period``); runs wrap around its end
  (the periodic steady state).

P_c = covered samples / samples; T_max = longest run of consecutive outage samples x dt (s).
``outage_maps`` is the single hot path every caller (evaluate, env, search) goes through; its
``native`` backend (C, CPU) and ``torch`` backend (block hierarchy, any device) give identical maps.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache, lru_cache
from typing import TYPE_CHECKING

from uavrl.core.lazy import lazy_import
import uavrl.core.stop as stop
from uavrl.core.errors import ConfigError, check_choice
from uavrl.physics import native
from uavrl.physics.allocator import keep_freed_memory
from uavrl.physics.outage import Stats, run_stats
from uavrl.physics.interference import proximity_labels, sample_mates, sinr_outage_maps
from uavrl.physics.curves.base import Curve
from uavrl.physics.scenario import Scenario
from uavrl.physics import threads as thread_policy
from uavrl.physics.threads import torch_threads, torch_threads_for
from uavrl.core.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

WINDOWS = ("horizon", "steady")
BACKENDS = ("auto", "native", "torch")
"""``native``: the C kernel (CPU only, :mod:`uavrl.physics.native`); ``torch``: the block hierarchy
in torch ops (any device); ``auto``: native on the CPU when it builds, else torch. Same maps."""


@dataclass(frozen=True)
class CoverageSpec(Settings):
    """Resolution of the coverage maps (``coverage.*``): ``grid_n`` points a side, ``dt`` s between samples."""

    section = "coverage"

    grid_n: int = setting(
        101, doc="grid points per side of linspace(-rho, rho, n)^2, kept inside the disk", ge=3, integer=True
    )
    dt: float = setting(0.1, doc="time between coverage samples", unit="s", gt=0.0)
    window: str = setting(
        "horizon",
        doc="horizon: t in [0, coverage.horizon), runs not wrapped | steady: one "
        "whole period of each design's motion, runs wrapped",
        choices=WINDOWS,
    )
    hole_threshold: float = setting(0.9, doc="a point with P_c below this is a coverage hole", ge=0.0, le=1.0)
    backend: str = setting(
        "auto", doc="auto: the C kernel on the CPU when it builds, else torch | native | torch", choices=BACKENDS
    )
    threads: int = setting(
        0,
        doc="threads of the C kernel; 0: chosen from the work size and the cores other "
        "processes leave free (uavrl.physics.threads)",
        ge=0,
        le=1024,
        integer=True,
    )
    horizon: float = setting(
        1000.0, doc="span of the horizon window, the same for every design (Table 1's tau)", unit="s", gt=0.0
    )


def window_lengths(curve: Curve, spec: CoverageSpec, params: Tensor | None = None) -> Tensor:
    """(B,): length in s of each design's coverage window: ``coverage.horizon``, or one period of
    its motion for ``steady`` (``params`` None: the family's default design)."""
    params = curve.complete(curve.default_design() if params is None else params).reshape(-1, curve.dim)
    if spec.window == "horizon":
        return torch.full((params.shape[0],), spec.horizon, dtype=torch.float64)
    return curve.period(params).to("cpu", torch.float64)


def window_length(curve: Curve, spec: CoverageSpec, params: Tensor | None = None) -> float:
    """The longest coverage window in s of designs ``params`` (None: the default design)."""
    return float(window_lengths(curve, spec, params).max())


def check_resolution(curve: Curve, spec: CoverageSpec, section: str = "coverage", params: Tensor | None = None) -> None:
    """A time step no longer than the shortest window of ``params`` (``<section>.dt``), so T_max
    and P_c are meaningful."""
    length = float(window_lengths(curve, spec, params).min())
    if spec.dt > length:
        raise ConfigError(
            f"{section}.dt={spec.dt:g} is out of range: allowed > 0 and <= the coverage window "
            f"({spec.window}) = {length:g} (s)"
        )


def user_grid(rho: float, n: int, dtype: torch.dtype | None = None) -> tuple[Tensor, Tensor]:
    """Ground points (P, 2) in m inside the disk of radius ``rho`` (``dtype``, None: float64), and
    the (n, n) mask they fill.

    The mask is indexed ``[iy, ix]`` (row = y), so ``map[mask] = values`` lays values out for imshow.
    Built once per (rho, n) and copied out (an evaluation at batch 1 would otherwise spend about as
    long on the grid as on its positions).
    """
    points, mask = _user_grid(float(rho), int(n))
    return points.to(torch.float64 if dtype is None else dtype, copy=True), mask.clone()


@lru_cache(maxsize=16)
def _user_grid(rho: float, n: int) -> tuple[Tensor, Tensor]:
    ax = torch.linspace(-rho, rho, n, dtype=torch.float64)
    yy, xx = torch.meshgrid(ax, ax, indexing="ij")
    mask = xx**2 + yy**2 <= (rho * (1.0 + 1e-9)) ** 2
    return torch.stack((xx[mask], yy[mask]), dim=-1), mask


def sample_count(length: float, dt: float) -> int:
    """Samples t = 0, dt, ... of a window of ``length`` s: ceil(length/dt), at least 1."""
    return max(1, math.ceil(length / dt - 1e-9))


def sample_times(
    curve: Curve, spec: CoverageSpec, dtype: torch.dtype | None = None, params: Tensor | None = None
) -> tuple[Tensor, bool]:
    """Sample times in s (``dtype``, None: float64) for the (longest) window of ``params`` (None: the
    default design), and whether outage runs wrap around the end."""
    n = sample_count(window_length(curve, spec, params), spec.dt)
    return torch.arange(n, dtype=torch.float64 if dtype is None else dtype) * spec.dt, spec.window == "steady"


TOP_BLOCK_S = 40.0
"""Duration in s of the coarsest blocks; each finer level is about 5 times shorter. Chosen by
measurement over chains of 10-40 s top blocks (docs/performance.md): 40 s, i.e. (400, 80, 16, 4)
samples at dt 0.1 s and (40, 8, 2) at dt 1 s, was fastest or within 10 % of it for both curves."""


FINEST_BLOCK = {"torch": 4, "native": 16}
"""Block size in samples at which the default chain stops, per backend: below it, samples are
tested one by one. Measured (docs/performance.md): the native kernel is 5-10 % faster stopping at
(40, 8) / (400, 80, 16) than at (40, 8, 2) / (400, 80, 16, 4); torch ops prefer smaller blocks."""


SINR_BRANCH = 8
"""Children per block in the SINR rule's chain: the kernel bounds 8 blocks at once (a lane each)."""
SINR_FINEST = 4
"""Samples per block at the last level of the SINR rule's chain (a vector of four samples)."""
SINR_TOP_S = 38.4
"""Longest top block (s) of the SINR rule's chain. Measured (docs/performance.md, the spiral under
full reuse, the kernel alone): (32, 4) at dt 1 s and (256, 32, 4) at dt 0.1 s were the fastest of
the chains tried (4-8 children per block, finest 4-16 samples)."""


def sinr_levels(dt: float) -> tuple[int, ...]:
    """The SINR rule's block sizes in samples: :data:`SINR_FINEST` times powers of
    :data:`SINR_BRANCH`, the top block at most :data:`SINR_TOP_S` long (``dt`` in s)."""
    top = SINR_FINEST
    while top * SINR_BRANCH * dt <= SINR_TOP_S:
        top *= SINR_BRANCH
    levels = [top]
    while levels[-1] > SINR_FINEST:
        levels.append(levels[-1] // SINR_BRANCH)
    return tuple(levels)


@lru_cache(maxsize=256)
def default_levels(dt: float, T: int, finest: int = FINEST_BLOCK["torch"]) -> tuple[int, ...]:
    """Block sizes in samples, coarsest first, each a multiple of the next, ending at <= ``finest``.

    The coarsest is the divisor of T nearest ``TOP_BLOCK_S / dt`` (within a factor 1.5, so no
    tail block is left over), else the number of the form 2^i 5^j nearest the target (it splits
    well; the tail of T is then sampled densely).
    """
    target = max(2, round(TOP_BLOCK_S / dt))
    near = [d for d in range(max(2, int(target / 1.5)), int(target * 1.5) + 1) if T % d == 0]
    smooth = [2**i * 5**j for i in range(40) for j in range(20) if 2 <= 2**i * 5**j <= 2 * target]
    size = min(near or smooth, key=lambda d: abs(d - target))
    levels = [min(size, max(T, 1))]
    while levels[-1] > finest:
        s = levels[-1]
        divs = [d for d in range(2, s) if s % d == 0]
        if not divs:
            break
        levels.append(min(divs, key=lambda d: abs(d - s / 5)))
    return tuple(levels)


def _fold(cnt: Tensor, pre: Tensor, suf: Tensor, inner: Tensor, lengths: Tensor) -> Stats:
    """Stats of the concatenation of consecutive blocks (last dim) of the given ``lengths``.

    A left-to-right scan over the blocks with elementwise ops on (...)-shaped slices (torch scans
    and reductions over a short last dim are slow): the trailing outage run grows by a block's
    length when the block is all outage, else restarts at its suffix.
    """
    lens = [int(x) for x in lengths]
    total, lead, run, longest = cnt[..., 0], pre[..., 0], suf[..., 0], inner[..., 0]
    open_ = lead == lens[0]  # no coverage seen yet
    for j in range(1, len(lens)):
        stop.check()  # a window of many blocks is a long loop
        p_j = pre[..., j]
        longest = torch.maximum(torch.maximum(longest, inner[..., j]), run + p_j)
        lead = torch.where(open_, lead + p_j, lead)
        dark = p_j == lens[j]
        open_ = open_ & dark
        run = torch.where(dark, run + lens[j], suf[..., j])
        total = total + cnt[..., j]
    return total, lead, run, longest


def _block_stats(full: Tensor, size: int) -> list[Tensor]:
    """Stats of blocks that are either fully covered (``full``) or fully in outage."""
    n = torch.full_like(full, size, dtype=torch.int32)
    zero = torch.zeros_like(n)
    out = torch.where(full, zero, n)
    return [torch.where(full, n, zero), out, out.clone(), out.clone()]


class _Hierarchy:
    """Per-level block centres C and reaches r (every sample of the block lies within r of C)."""

    def __init__(self, xy: Tensor, levels: tuple[int, ...], radius_sq: float) -> None:
        self.xy, self.levels, self.radius_sq = xy, levels, radius_sq
        self.work: list[tuple[int, int, int]] = []  # (block size, blocks, point-UAV pairs tested)
        R = radius_sq**0.5
        # The slack keeps rounding from deciding anything (~1 m^2 of float32 error on d^2 ~ 1e7 m^2
        # against 2 R slack ~ 2e3 m^2): undecided triples are sampled exactly in float64.
        slack = 1e-4 * R
        B, N, Tm, _ = xy.shape
        # Finest level from the samples; coarser ones from their children (reductions over a short
        # last dim are slow in torch, so blocks are folded with elementwise ops on strided slices).
        # A parent's reach max_j (|C_j - C| + r_j) bounds every sample's distance to its centre.
        xs, ys = xy[..., 0].reshape(B, N, -1, levels[-1]), xy[..., 1].reshape(B, N, -1, levels[-1])
        parts = self._fold_boxes(xs, ys)
        cx, cy = parts[0], parts[1]
        reach2 = torch.zeros_like(cx)
        for j in range(levels[-1]):
            reach2 = torch.maximum(reach2, (xs[..., j] - cx) ** 2 + (ys[..., j] - cy) ** 2)
        boxes = [(parts, reach2.sqrt())]
        for size, child in zip(levels[-2::-1], levels[:0:-1]):
            (lo_hi, r) = boxes[-1]
            F = size // child
            box = self._fold_boxes(*(v.reshape(B, N, -1, F) for v in lo_hi[2:]))
            rr = torch.zeros_like(box[0])
            for j in range(F):
                d = (
                    (lo_hi[0].view(B, N, -1, F)[..., j] - box[0]) ** 2
                    + (lo_hi[1].view(B, N, -1, F)[..., j] - box[1]) ** 2
                ).sqrt()
                rr = torch.maximum(rr, d + r.view(B, N, -1, F)[..., j])
            boxes.append((box, rr))
        self.tables = []
        for (cx, cy, *_), reach in reversed(boxes):
            inner = torch.where(R - reach - slack > 0, (R - reach - slack) ** 2, -1.0)
            outer = (R + reach + slack) ** 2
            # a block with a non-finite sample decides nothing: its samples are tested one by one
            bad = ~(torch.isfinite(cx) & torch.isfinite(cy) & torch.isfinite(reach))
            cx, cy = cx.masked_fill(bad, 0.0), cy.masked_fill(bad, 0.0)
            inner, outer = inner.masked_fill(bad, -1.0), outer.masked_fill(bad, math.inf)
            self.tables.append(torch.stack((cx, cy, inner, outer), -1))  # (B, N, K, 4)

    @staticmethod
    def _fold_boxes(x_lo: Tensor, y_lo: Tensor, x_hi: Tensor | None = None, y_hi: Tensor | None = None) -> list[Tensor]:
        """Bounding boxes of blocks along the last dim, from samples (``x_hi is None``) or from the
        children's boxes: [cx, cy, x_lo, y_lo, x_hi, y_hi]."""
        xh, yh = (x_lo, y_lo) if x_hi is None else (x_hi, y_hi)
        lx, ly, hx, hy = x_lo[..., 0], y_lo[..., 0], xh[..., 0], yh[..., 0]
        for j in range(1, x_lo.shape[-1]):
            lx, ly = torch.minimum(lx, x_lo[..., j]), torch.minimum(ly, y_lo[..., j])
            hx, hy = torch.maximum(hx, xh[..., j]), torch.maximum(hy, yh[..., j])
        return [0.5 * (lx + hx), 0.5 * (ly + hy), lx, ly, hx, hy]

    def top(self, px: Tensor, py: Tensor) -> list[Tensor]:
        """Stats (B, P, K) of the coarsest blocks; undecided ones are refined level by level."""
        cx, cy, inner, outer = self.tables[0].float().unbind(-1)  # (B, N, K)
        B, N, K = cx.shape
        # d^2 = |p|^2 + |C|^2 - 2 p.C as a float32 matrix product per UAV, (B, P, K) each; the
        # UAV loop keeps every reduction elementwise (torch reduces short middle dims slowly).
        a = torch.stack((px, py, torch.ones_like(px)), -1).float()
        p2 = (px**2 + py**2).float()[:, None]
        full = live = None
        d2s = []
        for i in range(N):
            stop.check()  # a pass's steps are its longest torch ops: a stop check before each
            c = torch.stack((-2 * cx[:, i], -2 * cy[:, i], cx[:, i] ** 2 + cy[:, i] ** 2), 1)  # (B, 3, K)
            d2 = torch.matmul(a, c).add_(p2)
            f, l_ = d2 <= inner[:, None, i], d2 <= outer[:, None, i]
            full = f if full is None else full.logical_or_(f)
            live = l_ if live is None else live.logical_or_(l_)
            d2s.append(d2)
        stats = _block_stats(full, self.levels[0])
        self.work.append((self.levels[0], full.numel(), full.numel() * N))
        mb, mp, mk = torch.nonzero(live.logical_and_(~full), as_tuple=True)
        if mb.numel():
            near = torch.stack([d2[mb, mp, mk] for d2 in d2s], -1) <= outer[mb, :, mk]  # (M, N)
            row, uav = torch.nonzero(near, as_tuple=True)
            sub = self.refine(1, mb, mp, mk, row, uav, px, py)
            for s_, v in zip(stats, sub):
                s_[mb, mp, mk] = v
        return stats

    def refine(
        self, level: int, bb: Tensor, bp: Tensor, bk: Tensor, row: Tensor, uav: Tensor, px: Tensor, py: Tensor
    ) -> Stats:
        """Stats of M mixed blocks of size ``levels[level-1]`` (design bb, point bp, index bk),
        given the (block row, UAV) pairs not yet decided for them."""
        stop.check()
        size = self.levels[level - 1]
        M = bb.numel()
        qb, qp, qk = bb.index_select(0, row), bp.index_select(0, row), bk.index_select(0, row)
        qx, qy = px.index_select(0, qp)[:, None], py.index_select(0, qp)[:, None]
        B, N = self.xy.shape[:2]
        if level == len(self.levels):
            self.work.append((1, M * size, row.numel() * size))
        else:
            self.work.append(
                (self.levels[level], M * (size // self.levels[level]), row.numel() * (size // self.levels[level]))
            )
        if level == len(self.levels):  # sample every instant of the block, exactly
            K = self.xy.shape[2] // size
            seg = self.xy.view(B * N * K, size, 2).index_select(0, (qb * N + uav) * K + qk)  # (Q, size, 2)
            d2 = (seg[..., 0] - qx) ** 2 + (seg[..., 1] - qy) ** 2
            hits = torch.zeros(M, size, dtype=torch.int32, device=seg.device)
            hits.index_add_(0, row, (d2 <= self.radius_sq).to(torch.int32))
            return run_stats(hits > 0)
        child = self.levels[level]
        F = size // child
        K = self.tables[level].shape[2] // F
        tab = self.tables[level].view(B * N * K, F, 4).index_select(0, (qb * N + uav) * K + qk)  # the children
        d2 = (tab[..., 0] - qx) ** 2 + (tab[..., 1] - qy) ** 2
        full_q = d2 <= tab[..., 2]
        live_q = d2 <= tab[..., 3]
        full = torch.zeros(M, F, dtype=torch.int32, device=bb.device).index_add_(0, row, full_q.to(torch.int32)) > 0
        live = torch.zeros(M, F, dtype=torch.int32, device=bb.device).index_add_(0, row, live_q.to(torch.int32)) > 0
        mixed = ~full & live
        stats = _block_stats(full, child)
        mm, mc = torch.nonzero(mixed, as_tuple=True)
        if mm.numel():
            new_id = torch.full((M, F), -1, dtype=torch.int64, device=bb.device)
            new_id[mm, mc] = torch.arange(mm.numel(), device=bb.device)
            qq, qc = torch.nonzero(live_q & mixed[row], as_tuple=True)
            sub = self.refine(level + 1, bb[mm], bp[mm], bk[mm] * F + mc, new_id[row[qq], qc], uav[qq], px, py)
            for s_, v in zip(stats, sub):
                s_[mm, mc] = v
        return _fold(*stats, torch.full((F,), child, dtype=torch.int32, device=bb.device))


def outage_maps(
    uav_xy: Tensor,
    points: Tensor,
    radius_sq: float,
    dt: float,
    wrap: bool = False,
    levels: tuple[int, ...] | None = None,
    backend: str = "auto",
    threads: int = 0,
) -> tuple[Tensor, Tensor]:
    """P_c (fraction) and T_max (s) per design and point from UAV positions.

    Exact at the sample level (every sample gets the brute force's answer d^2 <= R^2), fast by a
    hierarchy of time blocks: per UAV and block every sampled position lies within r of the
    block's centre C, so a point with |p - C| + r <= R is covered throughout the block and one
    with |p - C| - r > R is never covered by that UAV in it; undecided blocks are split into the
    next level's, and at the last level the samples are tested one by one. Two backends walk it:
    ``native`` per point in C (:mod:`uavrl.physics.native`, CPU), ``torch`` vectorised over all
    points with torch ops (:func:`hierarchy_maps`, any device). ``auto`` picks native on the CPU
    when it builds, else torch. Both give identical maps for any ``levels``.

    Args:
        uav_xy: (B, N, T, 2) UAV positions in m at the T sample times.
        points: (P, 2) ground points in m.
        radius_sq: coverage radius squared R^2 in m^2.
        dt: time between samples in s.
        wrap: outage runs wrap from the last sample to the first (a steady periodic window).
        levels: block sizes in samples, coarsest first, each a multiple of the next
            (default: :func:`default_levels` down to the backend's :data:`FINEST_BLOCK`).
        backend: ``auto``, ``native`` or ``torch`` (see :data:`BACKENDS`).
        threads: threads of the native kernel (0: :func:`uavrl.physics.threads.kernel_threads`).

    Returns:
        pc (B, P) in [0, 1] and tmax (B, P) in s, with tmax <= T dt.
    """
    _, N, T, _ = uav_xy.shape
    which = resolve_backend(backend, uav_xy.device, N)
    levels = levels or default_levels(dt, T, FINEST_BLOCK[which])
    native.check_levels(levels)
    if which == "torch":
        return hierarchy_maps(uav_xy, points, radius_sq, dt, wrap, levels)
    count, longest = native.outage_counts(uav_xy, points, radius_sq, wrap, levels, threads or None)
    return count.to(torch.float64) / T, longest.to(torch.float64) * dt


def resolve_backend(backend: str, device: torch.device | str = "cpu", n_uavs: int = 1) -> str:
    """The backend ``outage_maps`` runs: ``native`` or ``torch``.

    ``native`` that cannot run (on a GPU, more than 64 UAVs, no C compiler) is a
    :class:`~uavrl.core.errors.ConfigError` naming ``coverage.backend``; ``auto`` then uses torch
    (with a warning, once, when the kernel does not build).
    """
    check_choice("coverage.backend", backend, BACKENDS)
    dev = torch.device(device)
    if backend == "torch" or (backend == "auto" and (dev.type != "cpu" or n_uavs > native.MAX_UAVS)):
        return "torch"
    if dev.type != "cpu":
        raise ConfigError(f"coverage.backend=native runs on the CPU only, not on {dev}; use auto or torch")
    if n_uavs > native.MAX_UAVS:
        raise ConfigError(
            f"coverage.backend=native handles at most {native.MAX_UAVS} UAVs, got "
            f"scenario.N={n_uavs}; use auto or torch"
        )
    try:
        native.library()
    except native.NativeUnavailable as e:
        if backend == "native":
            raise ConfigError(f"coverage.backend=native: {e}") from e
        _warn_fallback(str(e))
        return "torch"
    return "native"


def sinr_maps(uav_xy: Tensor, points: Tensor, scenario: Scenario, spec: CoverageSpec) -> tuple[Tensor, Tensor]:
    """P_c and T_max (B, P) under the shared-channel rule (:mod:`uavrl.physics.interference`) from
    positions (B, N, T, 2): the native kernel's block hierarchy (``coverage.backend`` native, or
    auto on the CPU) or the exact torch path; the same maps."""
    _, N, T, _ = uav_xy.shape
    wrap = spec.window == "steady"
    if resolve_backend(spec.backend, uav_xy.device, N) == "torch":
        return sinr_outage_maps(uav_xy, points, scenario, spec.dt, wrap)
    levels = sinr_levels(spec.dt)
    mates = None
    if scenario.assignment == "proximity":  # in C where it applies, else in torch: the same masks
        mates = native.proximity_mates(uav_xy, scenario.n_channels, spec.threads or 1)  # ~1 ms per design
        if mates is None:
            mates = sample_mates(proximity_labels(uav_xy, scenario.n_channels))
    rule = native.Sinr(
        scenario.gamma0, scenario.H * scenario.H, scenario.gamma_eff, tuple(scenario.channels or range(N)), mates
    )
    count, longest = native.outage_counts(
        uav_xy, points, scenario.coverage_radius_sq, wrap, levels, spec.threads or None, rule
    )
    return count.to(torch.float64) / T, longest.to(torch.float64) * spec.dt


@cache
def _warn_fallback(reason: str) -> None:
    warnings.warn(
        f"coverage: native kernel unavailable ({reason}); using the slower torch backend", RuntimeWarning, stacklevel=3
    )


HIERARCHY_PASS = 1 << 24
"""Point-UAV-top-block triples per pass of :func:`hierarchy_maps`: designs are taken together up to
it, and one design's longer window is cut into slices of whole top blocks (the same maps: the run
statistics of the blocks are folded across the slices), with a stop check (:mod:`uavrl.core.stop`)
between the passes."""


def hierarchy_maps(
    uav_xy: Tensor,
    points: Tensor,
    radius_sq: float,
    dt: float,
    wrap: bool = False,
    levels: tuple[int, ...] | None = None,
) -> tuple[Tensor, Tensor]:
    """P_c and T_max by the block hierarchy in torch ops (any device: the GPU path).

    The hierarchy of :func:`outage_maps`, vectorised over all (design, point, UAV) triples: the
    top level as float32 matrix products (with a slack far above float32 rounding), undecided
    triples gathered level by level and sampled one by one in float64 at the last; run
    statistics are folded back up the levels. Arguments and results as in :func:`outage_maps`.
    """
    B, N, T, _ = uav_xy.shape
    levels = levels or default_levels(dt, T)
    dev = uav_xy.device
    top = levels[0]
    K, tail = divmod(T, top)
    lengths = torch.tensor([top] * K + ([tail] if tail else []), dtype=torch.int32, device=dev)
    points = points.to(uav_xy)
    px, py = points[:, 0].contiguous(), points[:, 1].contiguous()
    per_block = points.shape[0] * N  # point-UAV pairs of one design's top block
    chunk = max(1, HIERARCHY_PASS // max(1, per_block * max(K, 1)))  # designs per pass
    span = K if per_block * K <= HIERARCHY_PASS else max(1, HIERARCHY_PASS // max(1, per_block))  # top blocks per pass
    stop.phase("torch coverage")
    pcs, tms = [], []
    for b0 in range(0, B, chunk):
        xy = uav_xy[b0 : b0 + chunk]
        parts: list[list[Tensor]] = []
        for k0 in range(0, K, max(1, span)):  # a long window in slices of whole top blocks, a stop check between
            stop.check()
            k1 = min(K, k0 + span)
            parts.append(_Hierarchy(xy[:, :, k0 * top : k1 * top].contiguous(), levels, radius_sq).top(px, py))
        if tail:
            parts.append([s[..., None] for s in run_stats(_covered_dense(xy[:, :, K * top :], points, radius_sq))])
        cnt, pre, suf, inner = _fold(*(torch.cat(p, dim=-1) for p in zip(*parts)), lengths)
        if wrap:
            inner = torch.where(pre == T, inner, torch.maximum(inner, pre + suf))
        pcs.append(cnt.to(torch.float64) / T)
        tms.append(inner.to(torch.float64) * dt)
    return torch.cat(pcs), torch.cat(tms)


def work_profile(uav_xy: Tensor, points: Tensor, radius_sq: float, dt: float) -> list[dict[str, int]]:
    """How many (block, point, UAV) bound tests each level does: the work the hierarchy leaves."""
    T = uav_xy.shape[2]
    levels = default_levels(dt, T)
    K = T // levels[0]
    h = _Hierarchy(uav_xy[:, :, : K * levels[0]].contiguous(), levels, radius_sq)
    pts = points.to(uav_xy)
    h.top(pts[:, 0].contiguous(), pts[:, 1].contiguous())
    out: dict[int, dict[str, int]] = {}
    for size, blocks, pairs in h.work:
        row = out.setdefault(size, {"block_samples": size, "point_blocks": 0, "point_uav_tests": 0})
        row["point_blocks"] += blocks
        row["point_uav_tests"] += pairs
    return list(out.values())


def _covered_dense(xy: Tensor, points: Tensor, radius_sq: float) -> Tensor:
    """(B, P, T) covered mask by brute force from (B, N, T, 2) positions (for a short tail)."""
    d2 = ((points[None, :, None, None, :] - xy[:, None]) ** 2).sum(-1)  # (B, P, N, T)
    return (d2 <= radius_sq).any(2)


POSITION_PASS = 1 << 20
"""UAV-samples (designs x UAVs x times) per pass of :func:`positions_in_slices`: a longer window is
computed in time slices with a stop check between them (measured: 0.14 s a slice of the spiral at a
load of 4 on 2 cores)."""


def positions_in_slices(curve: Curve, params: Tensor, t: Tensor) -> tuple[Tensor, Tensor]:
    """Positions (B, N, T, 2) in m of designs ``params`` (B, D) at times ``t`` (T,) in s, in time
    slices of at most :data:`POSITION_PASS` UAV-samples with a stop check (:mod:`uavrl.core.stop`)
    between them (a position is a function of its own time only: the same numbers as one pass),
    and (B,) bool on the CPU: whether some position of the design is not finite (the largest
    |coordinate| is NaN or inf; amax propagates NaN, one pass instead of a boolean copy)."""
    B, N, T = params.shape[0], curve.scenario.N, t.shape[0]
    step = max(1, POSITION_PASS // max(1, B * N))
    if step < T:
        stop.phase("positions")
    xy: Tensor | None = None
    worst: Tensor | None = None
    for j0 in range(0, T, step):
        stop.check()
        part = curve.positions(params, t[j0 : j0 + step])
        if step >= T:
            xy = part
        else:
            if xy is None:
                xy = torch.empty((*part.shape[:2], T, 2), dtype=part.dtype, device=part.device)
            xy[:, :, j0 : j0 + step] = part
        most = part.flatten(1).abs().amax(-1)
        worst = most if worst is None else torch.maximum(worst, most)
    assert xy is not None and worst is not None
    return xy, ~torch.isfinite(worst).cpu()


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


@contextmanager
def hot_path_threads(
    curve: Curve, batch: int, spec: CoverageSpec, device: str | torch.device = "cpu", params: Tensor | None = None
) -> Iterator[None]:
    """torch's intra-op threads for evaluating ``batch`` designs ``params`` at ``spec``: one thread
    unless the positions (B, N, T) are large (:func:`uavrl.physics.threads.torch_threads_for`); the
    first call also sets the memory policy (:func:`uavrl.physics.allocator.keep_freed_memory`).
    No-op off the CPU."""
    if torch.device(device).type != "cpu":
        yield
        return
    keep_freed_memory()
    samples = sample_count(window_length(curve, spec, params), spec.dt)
    with torch_threads(torch_threads_for(batch * curve.scenario.N * samples, torch.get_num_threads())):
        yield


def power_beside_coverage(
    curve: Curve,
    params: Tensor,
    spec: CoverageSpec,
    energy_dt: float,
    energy_method: str = "default",
    device: str | torch.device = "cpu",
) -> bool:
    """Whether evaluating designs ``params`` (B, D) at ``spec`` computes the average power (sampled
    every ``energy_dt`` s) on a second thread beside :func:`coverage`: on the CPU with the native
    kernel only, under the rule of :func:`uavrl.physics.threads.power_beside_coverage` (small
    batches and no free core: one after the other)."""
    if torch.device(device).type != "cpu" or resolve_backend(spec.backend, device, curve.scenario.N) != "native":
        return False
    params = curve.complete(params).reshape(-1, curve.dim)
    batch = params.shape[0]
    span = float(curve.energy_span(curve.resolve_method(energy_method), params).max())

    def work() -> int:  # point-UAV-samples of the coverage path
        samples = sample_count(window_length(curve, spec, params), spec.dt)
        return batch * user_grid(curve.scenario.rho, spec.grid_n)[0].shape[0] * curve.scenario.N * samples

    return thread_policy.power_beside_coverage(
        work, batch * sample_count(span, energy_dt), spec.threads or None, native.default_threads()
    )


def coverage(curve: Curve, params: Tensor, spec: CoverageSpec, device: str | torch.device = "cpu") -> CoverageResult:
    """Coverage maps for each design row of ``params`` (B, D) at the resolution ``spec``.

    T_max is capped at the window's length: the last sample stands for the part of a step that
    is still inside the window, so a point never covered has T_max = the window, not T dt. A design
    whose positions are not all finite (a plugin curve's NaN) gets NaN maps, never "never covered":
    reports refuse it (:meth:`~uavrl.physics.evaluator.Evaluation.check_reportable`), searches rank
    it last. Positions only (no derivatives) are computed, under :func:`hot_path_threads`. Designs whose
    windows hold the same number of samples share one batched pass (all of them for the horizon
    window; for ``steady``, those of equal period), so each design's maps are exactly its own.
    """
    s = curve.scenario
    points, mask = user_grid(s.rho, spec.grid_n)
    params = curve.complete(params).reshape(-1, curve.dim)
    lengths = window_lengths(curve, spec, params)
    pc = torch.empty(params.shape[0], points.shape[0], dtype=torch.float64)
    tmax = torch.empty_like(pc)
    groups: dict[int, list[int]] = {}
    for i, length in enumerate(lengths.tolist()):
        groups.setdefault(sample_count(length, spec.dt), []).append(i)
    with hot_path_threads(curve, params.shape[0], spec, device, params):
        for n, rows in groups.items():
            idx = torch.tensor(rows, dtype=torch.long)
            t = torch.arange(n, dtype=torch.float64) * spec.dt
            xy, lost = positions_in_slices(curve, params.index_select(0, idx).to(device), t.to(device))
            if s.reuse:  # shared channels: the serving UAV's SINR decides (uavrl.physics.interference)
                p, m = sinr_maps(xy, points.to(device), s, spec)
            else:
                p, m = outage_maps(
                    xy,
                    points.to(device),
                    s.coverage_radius_sq,
                    spec.dt,
                    spec.window == "steady",
                    backend=spec.backend,
                    threads=spec.threads,
                )
            pc[idx], tmax[idx] = p.cpu().to(torch.float64), m.cpu().to(torch.float64)
            if lost.any():
                pc[idx[lost]] = tmax[idx[lost]] = float("nan")
    tmax = torch.minimum(tmax, lengths[:, None])
    return CoverageResult(pc, tmax, mask, points, spec.hole_threshold)
