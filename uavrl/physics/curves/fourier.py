"""Free-form family: each UAV flies its own smooth closed path, a truncated Fourier series.

UAV i (1..N) is at

    Q_i(t) = c_i + sum_{k=1..K} A_ik cos(k w t) + B_ik sin(k w t),   w = 2 pi / tau,

with its centre c_i = (cx_i, cy_i) (m), cosine terms A_ik = (ax_k_i, ay_k_i) and sine terms
B_ik = (bx_k_i, by_k_i) (m), K = ``curve.harmonics`` and the common period tau (s, last design
column as in every family). Velocity and acceleration are the series' exact derivatives,
V = sum k w (B cos - A sin), A = -sum (k w)^2 (A cos + B sin), so eq. (8) is evaluated exactly
(no finite differences). D = N (4K + 2) + 1 (71 for N = 5, K = 3).

Parameters are per UAV, in UAV order: cx_i, cy_i (config group ``curve.center``, 2N values:
cx1, cy1, cx2, ...), then for k = 1..K ax{k}_i, bx{k}_i, ay{k}_i, by{k}_i (group ``curve.coef``,
4KN values in that order). [] stands for the default design: every UAV on the ring of radius
``curve.ring`` (m) flown anticlockwise in one period, UAV i delayed by i tau/N, which is exactly the
oval family's a = b = ring with ``schedule=delay`` (tests/test_fourier.py checks positions,
power and maps).

Each UAV's schedule is inside its coefficients (a start offset is a phase shift of the terms, a
rotation a rotation of them), so ``curve.per_uav`` is refused.

Staying over the cell: :meth:`Fourier.radius_bound` is a certified upper bound on each UAV's
largest distance from the centre over the period (sampled |Q|^2 plus the curvature term of its
second derivative between samples); :meth:`Fourier.project` scales a UAV's path towards the centre
(its centre and terms together) until that bound is at most rho, so every design a solver moves
stays over the cell. A design given by hand whose path leaves the cell, or whose UAV stops (zero
speed: infinite induced power c2/v), is refused with one line (:meth:`Fourier.check_design`).

Average power: eq. (8) with the kinetic term m A.V, each UAV sampled at the midpoints of
``energy.dt``-long steps over one period (the midpoint rule of a smooth periodic function), the
mean over the N UAVs (the fleet's energy per UAV and second: the UAVs' paths differ).

The fixed-wing limits (``flight.*``) bind by default for this family (``flight.enforce: null``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from uavrl.core.errors import ConfigError
from uavrl.core.lazy import lazy_import
from uavrl.physics.curves.base import Curve, Extra, Kinematics, Param, Polar, Where, design_prefix, sampled_mean
from uavrl.physics.curves.registry import register_curve
from uavrl.physics.energy import power_eq8
from uavrl.physics.scenario import RIM_RTOL

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

CHECK_SAMPLES_PER_HARMONIC = 64
"""Samples of one period per harmonic at which :meth:`Fourier.radius_bound` and
:meth:`Fourier.check_design` read a path (at least 64 per turn of the fastest term)."""

STOPPED_MPS = 1e-9
"""A sampled speed at or below this (m/s) is a stop: a fixed wing at rest needs infinite power."""


@register_curve
class Fourier(Curve):
    """N closed Fourier paths of K harmonics with a common period (module docstring)."""

    name = "fourier"
    params = ()  # per UAV and harmonic: built per instance from scenario.N and curve.harmonics
    per_uav_groups = ()  # the schedule is in each UAV's coefficients
    groups = ("center", "coef")
    extras = (
        Extra("harmonics", int, 3, low=1, high=16, doc="K, the Fourier terms of each coordinate"),
        Extra(
            "ring",
            float,
            2600.0,
            low=0.0,
            high="rho",
            unit="m",
            doc="radius of the default design's ring (every UAV on it, delayed by i tau/N)",
        ),
    )
    flight_limits = True
    doc = "Default design: the ring of radius curve.ring, UAV i delayed by i tau/N (the oval family's a = b)."

    def __init__(self, scenario, per_uav: Sequence[str] = (), **options: float | str) -> None:  # type: ignore[no-untyped-def]
        if per_uav:
            raise ConfigError(
                f"curve.per_uav=[{','.join(map(str, per_uav))}] is refused for curve=fourier: each UAV's "
                "start offset and rotation are in its own coefficients; allowed curve.per_uav=[]"
            )
        super().__init__(scenario, **options)
        n, k = scenario.N, int(self.harmonics)
        rho, ring = scenario.rho, float(self.ring)
        own: list[Param] = []
        for i in range(1, n + 1):
            phi = 2.0 * math.pi * i / n  # the oval's delay schedule: omega (t - i tau/N) = omega t - phi
            c, s = ring * math.cos(phi), ring * math.sin(phi)
            for d, axis in enumerate("xy"):
                own.append(
                    Param(
                        f"c{axis}{i}",
                        0.0,
                        box=(-0.5 * rho, 0.5 * rho),
                        unit="m",
                        group="center",
                        index=2 * (i - 1) + d,
                        doc=f"{axis} of UAV {i}'s centre",
                    )
                )
            for h in range(1, k + 1):
                first = h == 1
                values = {
                    "ax": c if first else 0.0,
                    "bx": s if first else 0.0,
                    "ay": -s if first else 0.0,
                    "by": c if first else 0.0,
                }
                for j, (term, value) in enumerate(values.items()):
                    own.append(
                        Param(
                            f"{term}{h}_{i}",
                            value,
                            box=(-rho, rho),
                            unit="m",
                            group="coef",
                            index=4 * k * (i - 1) + 4 * (h - 1) + j,
                            doc=f"UAV {i}: {'cos' if term[0] == 'a' else 'sin'}({h} w t) term of {term[1]}",
                        )
                    )
        tau = type(self).params[-1]
        self.params = (*own, tau)
        self.param_names = tuple(p.name for p in self.params)
        self.own_names = tuple(p.name for p in own)
        self.dim = len(self.params)
        self.tau_index = self.dim - 1
        self.block = 2 + 4 * k

    # ---- the series ------------------------------------------------------------------------
    def terms(self, params: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Centres (B, N, 2), cosine terms A and sine terms B (B, N, K, 2) of designs (B, D), in m."""
        n, k = self.scenario.N, int(self.harmonics)
        blocks = params[:, : n * self.block].reshape(-1, n, self.block)
        coef = blocks[..., 2:].reshape(-1, n, k, 4)  # ax, bx, ay, by
        return blocks[..., :2], coef[..., 0::2], coef[..., 1::2]

    def state(self, params: Tensor, t: Tensor, derivatives: bool = False) -> Kinematics:
        """All N UAVs at times ``t`` (s; (T,) shared or (B, T) per design) for designs (B, D):
        (B, N, T, 2) positions in m, and with ``derivatives`` velocities (m/s) and accelerations (m/s^2)."""
        centre, a, b = self.terms(params)
        return self._series(centre, a, b, 2.0 * math.pi / self.tau_of(params), t, derivatives)

    def _series(self, centre: Tensor, a: Tensor, b: Tensor, omega: Tensor, t: Tensor, derivatives: bool) -> Kinematics:
        """The series of centres (B, M, 2) and terms (B, M, K, 2) of M UAVs at angular rate ``omega`` (B,)
        rad/s and times ``t`` (s; (T,) or (B, T)): (B, M, T, 2) positions, velocities, accelerations."""
        k = int(self.harmonics)
        h = torch.arange(1, k + 1, dtype=centre.dtype, device=centre.device)
        t = t if t.dim() == 2 else t[None, :]
        angle = (omega[:, None] * t)[:, None, :] * h[None, :, None]  # (B, K, T)
        cos, sin = torch.cos(angle), torch.sin(angle)
        pos = centre[:, :, None, :] + torch.einsum("bnkd,bkt->bntd", a, cos) + torch.einsum("bnkd,bkt->bntd", b, sin)
        if not derivatives:
            return Kinematics(pos.contiguous())
        rate = omega[:, None] * h[None, :]  # (B, K): k w in rad/s
        a_w, b_w = a * rate[:, None, :, None], b * rate[:, None, :, None]
        vel = torch.einsum("bnkd,bkt->bntd", b_w, cos) - torch.einsum("bnkd,bkt->bntd", a_w, sin)
        acc = -(
            torch.einsum("bnkd,bkt->bntd", a_w * rate[:, None, :, None], cos)
            + torch.einsum("bnkd,bkt->bntd", b_w * rate[:, None, :, None], sin)
        )
        return Kinematics(pos.contiguous(), vel, acc)

    def kinematics(self, params: Tensor, t: Tensor, derivatives: bool = False) -> Kinematics:
        params = self.complete(params).reshape(-1, self.dim).to(device=t.device, dtype=t.dtype)
        return self.state(params, t, derivatives)

    def uav_kinematics(
        self, params: Tensor, uav: Tensor, t: Tensor, schedule: tuple[Tensor, Tensor] | None = None
    ) -> Kinematics:
        """UAV ``uav[s]`` of design ``params[s]`` (S, D) at time ``t[s]`` (S,) s, each (S, 2) (the series'
        exact derivatives, as :meth:`state`; no schedule: it is in the coefficients)."""
        centre, a, b = self.terms(params)  # only UAV uav[s]'s series is summed: (S, 1, ...)
        k = a.shape[2]
        pick = uav[:, None, None]
        centre = centre.gather(1, pick.expand(-1, 1, 2))
        a, b = (x.gather(1, pick[..., None].expand(-1, 1, k, 2)) for x in (a, b))
        kin = self._series(centre, a, b, 2.0 * math.pi / self.tau_of(params), t[:, None], True)  # (S, 1, 1, 2)
        assert kin.vel is not None and kin.acc is not None
        return Kinematics(*(x[:, 0, 0] for x in (kin.pos, kin.vel, kin.acc)))

    def flight_corners(self, params: Tensor) -> Tensor:
        """No corners (B, 0): every UAV's series is smooth all round."""
        return torch.zeros(params.shape[0], 0, dtype=torch.float64, device=params.device)

    @property
    def flight_knots(self) -> int:  # type: ignore[override]
        """16 per harmonic: the fastest term turns K times a period."""
        return 16 * int(self.harmonics)

    def offsets(self, params: Tensor) -> tuple[Tensor, Tensor]:
        """No common schedule: each UAV's offset and rotation are in its coefficients (zeros)."""
        zero = torch.zeros(self.scenario.N, dtype=torch.float64, device=params.device)
        return zero, zero

    def local_polar(self, params: Tensor, tl: Tensor, derivatives: bool = False) -> Polar:
        raise NotImplementedError("curve=fourier has no common path: each UAV's is its own (Fourier.state)")

    # ---- formations: UAVs circling the centre ---------------------------------------------------
    def circling_design(
        self,
        xy: Tensor,
        harmonic: Tensor | Sequence[int] | int = 1,
        sign: Tensor | Sequence[int] | int = 1,
        tau: float | None = None,
    ) -> Tensor:
        """(1, D): UAV i circling the cell's centre through its position ``xy[i]`` (m) at t = 0,
        ``harmonic[i]`` laps per period tau (s; None: the family's default), anticlockwise where
        ``sign[i]`` is +1, clockwise where -1: Q_i(t) = Rot(sign m w t) xy_i, i.e. the cosine term
        A = xy_i and the sine term B = sign J xy_i (J: a quarter turn) at harmonic m."""
        n, k = self.scenario.N, int(self.harmonics)
        xy = torch.as_tensor(xy, dtype=torch.float64).reshape(n, 2)
        m = torch.as_tensor(harmonic, dtype=torch.long).expand(n)
        sg = torch.as_tensor(sign, dtype=torch.float64).expand(n)
        if bool(((m < 1) | (m > k)).any()) or not bool((sg.abs() == 1).all()):
            raise ConfigError(
                f"circling_design: harmonics {m.tolist()} must lie in 1..curve.harmonics = {k} and "
                f"signs {sg.tolist()} be +1 or -1"
            )
        d = torch.zeros(1, self.dim, dtype=torch.float64)
        for i in range(n):
            x, y, h, s_ = float(xy[i, 0]), float(xy[i, 1]), int(m[i]), float(sg[i])
            at = i * self.block + 2 + 4 * (h - 1)  # ax, bx, ay, by of harmonic h
            d[0, at : at + 4] = torch.tensor([x, -s_ * y, y, s_ * x], dtype=torch.float64)
        d[0, -1] = float(self.params[-1].default if tau is None else tau)
        return d

    def circling(self, params: Tensor) -> tuple[Tensor, Tensor, Tensor] | None:
        """For one design (1, D) whose every UAV circles the cell's centre (centre 0, one harmonic m_i
        with B = +-J A): positions at t = 0 (N, 2) in m, harmonics (N,) and signs (N,); else None.
        Terms are compared to 1e-12 of the path's size (float64 rounding of designs given in m)."""
        params = self.complete(params).reshape(-1, self.dim)
        if params.shape[0] != 1:
            raise ValueError("circling reads one design")
        centre, a, b = self.terms(params)
        centre, a, b = centre[0], a[0], b[0]  # (N, 2), (N, K, 2)
        size = torch.sqrt((a**2).sum(-1) + (b**2).sum(-1))  # (N, K)
        tol = 1e-12 * float(size.max().clamp_min(1.0))
        if float(centre.abs().max()) > tol:
            return None
        on = size > tol
        if not bool((on.sum(-1) == 1).all()):
            return None
        m = on.to(torch.long).argmax(-1)
        rows = torch.arange(len(m))
        am, bm = a[rows, m], b[rows, m]  # (N, 2)
        turn = torch.stack((-am[:, 1], am[:, 0]), -1)  # J A
        plus, minus = (bm - turn).abs().amax(-1) <= tol, (bm + turn).abs().amax(-1) <= tol
        if not bool((plus | minus).all()):
            return None
        return am.clone(), m + 1, torch.where(plus, 1.0, -1.0).to(torch.float64)

    # ---- staying over the cell ----------------------------------------------------------------
    def _samples(self, params: Tensor) -> tuple[Tensor, Tensor]:
        """(B, M) sample times over one period (s) and the step (B, 1) between them."""
        m = CHECK_SAMPLES_PER_HARMONIC * int(self.harmonics)
        tau = self.tau_of(params)[:, None]
        j = torch.arange(m, dtype=params.dtype, device=params.device)
        return j * tau / m, tau / m

    def radius_bound(self, params: Tensor) -> Tensor:
        """(B, N): a certified upper bound in m on each UAV's largest distance from the cell's centre.

        f = |Q|^2 is sampled at M equal steps h of the period; between two samples f exceeds the
        larger by at most h^2 max|f''| / 8, and |f''| = 2 |V.V + Q.A| <= 2 (Vb^2 + Qb Ab) with
        Qb = |c| + S_0, Vb = S_1, Ab = S_2, S_p = sum_k (k w)^p sqrt(|A_k|^2 + |B_k|^2) (each term's
        largest magnitude)."""
        params = self.complete(params).reshape(-1, self.dim)
        t, h = self._samples(params)
        pos = self.state(params, t).pos
        peak = (pos**2).sum(-1).amax(-1)  # (B, N)
        centre, a, b = self.terms(params)
        size = torch.sqrt((a**2).sum(-1) + (b**2).sum(-1))  # (B, N, K)
        rate = (2.0 * math.pi / self.tau_of(params))[:, None] * torch.arange(
            1, int(self.harmonics) + 1, dtype=params.dtype, device=params.device
        )[None, :]  # (B, K)
        s0, s1, s2 = ((size * rate[:, None, :] ** p).sum(-1) for p in (0, 1, 2))
        q = torch.sqrt((centre**2).sum(-1)) + s0
        return torch.sqrt(peak + h**2 * (s1**2 + q * s2) / 4.0)

    def project(self, params: Tensor, fixed: frozenset[str] = frozenset()) -> Tensor:
        """Each UAV whose :meth:`radius_bound` exceeds rho and whose centre and terms are all
        searched has its path scaled towards the cell's centre (c and every term by rho/bound),
        so it stays over the cell; a UAV with an unsearched parameter is left as it is."""
        params = self.complete(params).reshape(-1, self.dim).clone()
        n = self.scenario.N
        bound = self.radius_bound(params)  # (B, N)
        scale = torch.clamp(self.scenario.rho / bound, max=1.0)
        movable = torch.tensor(
            [not any(self.param_names[u * self.block + j] in fixed for j in range(self.block)) for u in range(n)],
            device=params.device,
        )
        scale = torch.where(movable[None, :] & torch.isfinite(scale), scale, torch.ones_like(scale))
        blocks = params[:, : n * self.block].reshape(-1, n, self.block) * scale[..., None]
        params[:, : n * self.block] = blocks.reshape(-1, n * self.block)
        return params

    def box_extent(self, design: Tensor, box: Tensor, searched: Tensor) -> tuple[Tensor, Tensor]:
        """What a search box reaches at the samples :meth:`check_design` reads, each (N, M, 2) in m:
        |x|, |y| of every UAV at the box's middle (the ``searched`` (D,) columns at the middle of
        ``box`` (2, D), the others at ``design`` (1, D)), and how far the box moves them, the sum over
        the searched parameters of half the box's width x |its cos or sin| (1 for a centre).

        x(t) and y(t) are each linear in the parameters and every parameter moves only one of them
        (cx, ax, bx move x; cy, ay, by move y), so at a sample time the positions of the box fill
        the rectangle |x| <= |x_mid| + spread_x, |y| <= |y_mid| + spread_y, whose corner a corner of
        the box reaches. The path's shape over a period does not depend on tau."""
        design = self.complete(design).reshape(1, self.dim)
        mid = torch.where(searched, 0.5 * (box[0] + box[1]), design[0])[None]
        half = torch.where(searched, 0.5 * (box[1] - box[0]), torch.zeros_like(mid[0]))[None]
        t, _ = self._samples(mid)
        pos = self.state(mid, t).pos[0].abs()  # (N, M, 2)
        centre, a, b = (x[0].abs() for x in self.terms(half))  # (N, 2), (N, K, 2)
        h = torch.arange(1, int(self.harmonics) + 1, dtype=mid.dtype)
        angle = h[:, None] * (2.0 * math.pi / self.tau_of(mid)) * t  # (K, M)
        spread = (
            centre[:, None, :]
            + torch.einsum("nkd,km->nmd", a, torch.cos(angle).abs())
            + torch.einsum("nkd,km->nmd", b, torch.sin(angle).abs())
        )
        return pos, spread

    def box_reach(self, design: Tensor, box: Tensor, searched: Tensor, scale: float = 1.0) -> Tensor:
        """(N,): each UAV's largest sampled distance from the cell's centre in m over every design of
        the box shrunk by ``scale`` about its middle (:meth:`box_extent`; exact, not a bound)."""
        return _reach(*self.box_extent(design, box, searched), scale)

    def check_box(self, design: Tensor, box: Tensor, fixed: frozenset[str]) -> None:
        """Refuse a box in which a UAV with some parameters searched and some not (which
        :meth:`project` leaves as it is) can fly out of the cell (:meth:`box_reach`), naming the
        boxes of its searched groups and the largest boxes, shrunk about their middles, that keep
        every such UAV over the cell."""
        n, block = self.scenario.N, self.block
        searched = torch.tensor([name not in fixed for name in self.param_names])
        per_uav = searched[: n * block].reshape(n, block)
        partial = per_uav.any(-1) & ~per_uav.all(-1)
        if not partial.any():
            return
        allowed = self.scenario.rho * (1.0 + RIM_RTOL)
        pos, spread = self.box_extent(design, box, searched)
        reach = _reach(pos, spread, 1.0)
        bad = torch.nonzero(partial & (reach > allowed)).reshape(-1)
        if not len(bad):
            return
        u = int(bad[0])
        cols = [j for j in range(u * block, (u + 1) * block) if searched[j]]
        names = ", ".join(self.param_names[j] for j in cols[:3]) + (", ..." if len(cols) > 3 else "")
        groups = [g for g in self.groups if any(self.params[j].group == g for j in cols)]
        first = [self.group_members()[g][0] for g in groups]
        now = " and ".join(f"curve.box.{g}=[{float(box[0, j]):g},{float(box[1, j]):g}]" for g, j in zip(groups, first))
        what = (
            f"{now}: a design of that box flies UAV {u + 1} (searched: {names}; the rest of its centre and "
            f"terms fixed, so it is never scaled back over the cell) out to {float(reach[u]):.6g} m from the "
            f"centre, beyond scenario.rho = {self.scenario.rho:g} m"
        )

        def fits(scale: float) -> bool:  # every partly searched UAV over the cell in the box shrunk by ``scale``
            return float(_reach(pos, spread, scale)[partial].max()) <= allowed

        if not fits(0.0):
            raise ConfigError(
                f"{what}: even the middle of the box leaves the cell: centre the box on a design "
                "inside it, or search all of that UAV's centre and terms"
            )
        lo, hi = 0.0, 1.0  # the largest shrink factor that keeps every partly searched UAV over the cell
        for _ in range(60):
            lo, hi = (0.5 * (lo + hi), hi) if fits(0.5 * (lo + hi)) else (lo, 0.5 * (lo + hi))
        shown = " and ".join(f"curve.box.{g}=[{a:g},{b:g}]" for g, (a, b) in zip(groups, _shrunk_boxes(box, first, lo)))
        raise ConfigError(f"{what}: allowed {shown} (or search all of that UAV's centre and terms)")

    def feasible(self, params: Tensor) -> Tensor:
        """(B,): every UAV's sampled path inside the cell and never at rest (:meth:`check_design`)."""
        return self._violations(params)[0] < 0

    def _violations(self, params: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Per design (B,): the first bad UAV (-1: none), and per UAV (B, N) the sampled largest
        radius (m), least speed (m/s) and the sample time (s) of that least speed."""
        params = self.complete(params).reshape(-1, self.dim)
        t, _ = self._samples(params)
        kin = self.state(params, t, derivatives=True)
        radius = torch.sqrt((kin.pos**2).sum(-1)).amax(-1)
        speed, at = torch.sqrt((kin.vel**2).sum(-1)).min(-1)
        bad = (radius > self.scenario.rho * (1.0 + RIM_RTOL)) | (speed <= STOPPED_MPS)
        first = torch.where(bad.any(-1), bad.to(torch.int8).argmax(-1), torch.full_like(at[:, 0], -1))
        return first, radius, speed, torch.gather(t, 1, at)

    def check_design(self, params: Tensor, where: Where = "") -> None:
        first, radius, speed, at = self._violations(params)
        bad = torch.nonzero(first >= 0)
        if not len(bad):
            return
        r = int(bad[0])
        u = int(first[r])
        prefix = design_prefix(where, r, params.shape[0])
        rho = self.scenario.rho
        if float(radius[r, u]) > rho * (1.0 + RIM_RTOL):
            raise ConfigError(
                f"{prefix}curve=fourier: UAV {u + 1}'s path leaves the cell: it reaches "
                f"{float(radius[r, u]):.6g} m from the centre; allowed <= scenario.rho = {rho:g} (m) "
                f"(scale its curve.center and curve.coef down)"
            )
        raise ConfigError(
            f"{prefix}curve=fourier: UAV {u + 1} stops (speed {float(speed[r, u]):.3g} m/s at "
            f"t = {float(at[r, u]):.6g} s): a fixed wing at rest needs infinite power c2/v; allowed "
            f"a path whose speed stays > 0"
        )

    # ---- energy ----------------------------------------------------------------------------
    def average_power(self, params: Tensor, method: str = "default", dt: float = 1.0) -> Tensor:
        """Mean over the N UAVs of each UAV's average power in W over one period: eq. (8) with
        m A.V at the midpoints of ``dt``-long steps (``exact``, the only method)."""
        method, params = self.energy_rows(params, method, dt)

        def power(rows: Tensor, t: Tensor, length: Tensor) -> Tensor:
            return power_eq8(self.state(rows, t, derivatives=True), self.scenario).flatten(1)

        return sampled_mean(params, self.period(params), dt, True, power)


def _reach(pos: Tensor, spread: Tensor, scale: float) -> Tensor:
    """(N,): the largest corner radius in m over the samples of the rectangles ``pos`` + ``scale`` x
    ``spread`` (:meth:`Fourier.box_extent`)."""
    return torch.sqrt(((pos + scale * spread) ** 2).sum(-1)).amax(-1)


def _shrunk_boxes(box: Tensor, cols: list[int], scale: float) -> list[tuple[float, float]]:
    """The boxes (low, high) of columns ``cols`` of ``box`` (2, D) shrunk by ``scale`` about their
    middles, rounded inwards to 3 significant digits of their half-width (m)."""
    out = []
    for j in cols:
        lo, hi = float(box[0, j]), float(box[1, j])
        mid, half = 0.5 * (lo + hi), 0.5 * scale * (hi - lo)
        step = 10.0 ** (math.floor(math.log10(half)) - 2) if half > 0 else 0.0
        if step:
            out.append((math.ceil((mid - half) / step) * step, math.floor((mid + half) / step) * step))
        else:
            out.append((mid, mid))
    return out
