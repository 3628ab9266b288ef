"""A grid-free certificate of worst T_max = 0: every point of the cell covered at every instant.

The maps read coverage on a finite grid; an instant's uncovered point can fall between grid points.
For two kinds of motion the continuum question has an exact answer without any grid:

* **A rigidly rotating formation** (every UAV circles the cell's centre with one angular velocity,
  each on its own radius): the UAVs' ground disks of the coverage radius R turn together about the
  centre, and so does the cell. The cell is covered at every instant iff it is covered at one, i.e.
  iff the covering radius of the UAVs' positions over the cell, max over points p of the cell of the
  distance from p to the nearest UAV, is at most R (:func:`covering_radius`, :func:`static_cover`).
  The maximum of that distance over a disk is attained at a Voronoi vertex inside the cell, at a
  point where a Voronoi edge (a bisector) meets the rim, or at the rim point farthest from one UAV
  (inside that UAV's cell a distance to one point is largest on the boundary, and on the rim at the
  antipode of the UAV's direction), so evaluating it at those finitely many candidates gives its
  exact maximum: each candidate is a point of the cell (no overestimate) and the maximiser is one of
  them (no underestimate).
* **Concentric rings** of equally spaced UAVs, each ring rotating at its own speed and direction:
  the n UAVs of a ring at radius r cover, at every rotation angle, exactly the ground points at
  distances s from the centre with s^2 + r^2 - 2 s r cos(pi/n) <= R^2 (the worst point of the circle
  of radius s lies midway between two UAVs), a band [s_lo, s_hi] (:func:`ring_band`). If the bands
  of the rings cover [0, rho], every point is covered at every instant whatever the rings' phases
  and speeds (:func:`rings_cover`). This is sufficient, not necessary: rings whose gaps never line
  up may cover more than their bands.

* **A rigidly rotating formation on shared channels** (``scenario.channels`` with reuse, a static
  assignment): the SINR map turns with the UAVs, so again the cell is covered at every instant iff
  it is at one. A point p is served by its nearest UAV s and covered iff
  SNR_s >= gamma (1 + sum of the SNR of the other UAVs on s's channel) (:mod:`uavrl.physics.interference`).
  :func:`sinr_static_cover` bounds that on squares that tile the cell, refined where a bound fails:
  on a square Q, any UAV that can be the nearest somewhere in Q (its least distance to Q at most
  every UAV's greatest) serves with at least the SNR at its greatest distance to Q, against at most
  the interference at each co-channel UAV's least distance; if that holds for every such UAV, every
  point of Q is covered. It is sufficient (a cover whose least SINR margin lies below what the
  finest squares resolve is not certified), and every square is checked, so it never certifies a
  cell with a hole. Its slack is in dB: the least bound's margin over gamma.

Rounding: a certificate is claimed only with a slack of at least :data:`CERT_MARGIN_M` (the
covering radius, or the largest gap between bands, computed in float64 from metres of order
rho, is exact to about 1e-9 m for well-spread UAVs; a near-collinear triple's Voronoi vertex is less
accurate, and the millimetre margin keeps that on the safe side).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations
from collections.abc import Sequence

import numpy as np

CERT_MARGIN_M = 1e-3
"""Least slack in m (R less the covering radius, or the narrowest overlap of the rings' bands) for
which a cover is certified; closer calls are reported as not certified."""


@dataclass(frozen=True)
class Certificate:
    """Whether every point of the cell is within R of some UAV at every instant (``covered``), and by
    how much: ``slack_m`` = R less the least radius that would still cover (negative: the cover
    fails by that much), ``witness`` the point of the cell (m) farthest from the cover at t = 0, and
    for rings the radial ``bands`` (m) each ring covers at every instant."""

    covered: bool
    slack_m: float
    needed_radius_m: float
    witness: tuple[float, float]
    kind: str
    bands: tuple[tuple[float, float], ...] = ()
    slack_db: float = math.nan
    """On shared channels (:func:`sinr_static_cover`): the least SINR margin over gamma in dB that the
    squares prove (certified: >= 0), or the margin read at the witness (not certified; negative: a
    hole there; positive: the finest squares could not decide)."""

    def to_json(self) -> dict[str, object]:
        """The certificate as JSON: a number that does not exist (the needed radius of rings, whose
        bands are what covers; the slack of rings that cover no whole circle; a slack in m or in dB
        where the other one measures) is null."""
        return {
            "status": "certified_feasible" if self.covered else "not_certified",
            "kind": self.kind,
            "slack_m": _finite(self.slack_m),
            "needed_radius_m": _finite(self.needed_radius_m),
            "witness_m": list(self.witness),
            "bands_m": [list(b) for b in self.bands],
            "slack_db": _finite(self.slack_db),
        }


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _nearest(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Distance in m from each of ``points`` (P, 2) to the nearest of ``centres`` (N, 2)."""
    d = np.sqrt(((points[:, None, :] - centres[None, :, :]) ** 2).sum(-1))
    return d.min(-1)


def _candidates(centres: np.ndarray, rho: float) -> np.ndarray:
    """Points of the closed cell (radius ``rho`` m) among which the farthest from ``centres`` lies:
    circumcentres of every triple, the rim's crossings of every pair's bisector, the rim's farthest
    point from every centre, and the centre's own rim point where a UAV sits at the centre."""
    pts: list[np.ndarray] = []
    c = np.asarray(centres, dtype=np.float64)
    n = len(c)
    # the rim point farthest from each UAV (any rim point for a UAV at the centre)
    norm = np.hypot(c[:, 0], c[:, 1])
    safe = np.where(norm > 0, norm, 1.0)
    far = np.where((norm > 0)[:, None], -rho * c / safe[:, None], np.array([[rho, 0.0]]))
    pts.append(far)
    if n >= 2:
        i, j = np.array(list(combinations(range(n), 2))).T
        a, b = c[i], c[j]
        mid, d = 0.5 * (a + b), b - a
        dn = np.hypot(d[:, 0], d[:, 1])
        ok = dn > 0
        u = np.stack((-d[:, 1], d[:, 0]), -1) / np.where(ok, dn, 1.0)[:, None]  # unit direction of the bisector
        # mid + t u on the rim: t^2 + 2 t (mid.u) + |mid|^2 - rho^2 = 0
        p = (mid * u).sum(-1)
        q = (mid**2).sum(-1) - rho**2
        disc = p * p - q
        ok &= disc >= 0
        root = np.sqrt(np.where(ok, disc, 0.0))
        for t in (-p + root, -p - root):
            pts.append((mid + t[:, None] * u)[ok])
    if n >= 3:
        tri = np.array(list(combinations(range(n), 3)))
        a, b, e = c[tri[:, 0]], c[tri[:, 1]], c[tri[:, 2]]
        ba, ea = b - a, e - a
        den = 2.0 * (ba[:, 0] * ea[:, 1] - ba[:, 1] * ea[:, 0])
        ok = den != 0
        den = np.where(ok, den, 1.0)
        b2, e2 = (ba**2).sum(-1), (ea**2).sum(-1)
        ux = (ea[:, 1] * b2 - ba[:, 1] * e2) / den
        uy = (ba[:, 0] * e2 - ea[:, 0] * b2) / den
        pts.append((a + np.stack((ux, uy), -1))[ok])
    allp = np.concatenate(pts)
    norm = np.hypot(allp[:, 0], allp[:, 1])
    keep = norm <= rho * (1.0 + 1e-9)  # rim points computed a few ulps outside are rim points
    allp, norm = allp[keep], norm[keep]
    return np.where((norm > rho)[:, None], allp * (rho / np.maximum(norm, rho))[:, None], allp)


def covering_radius(centres: np.ndarray, rho: float) -> tuple[float, tuple[float, float]]:
    """The least R in m such that disks of radius R about ``centres`` (N, 2) (m) cover the disk of
    radius ``rho`` (m) about the origin, and the point of that disk farthest from every centre."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    if len(c) == 0:
        raise ValueError("covering_radius needs at least one centre")
    cand = _candidates(c, rho)
    dist = _nearest(cand, c)
    k = int(np.argmax(dist))
    return float(dist[k]), (float(cand[k, 0]), float(cand[k, 1]))


def static_cover(centres: np.ndarray, radius: float, rho: float) -> Certificate:
    """Certificate for a rigidly rotating formation whose UAVs are at ``centres`` (N, 2) m at one
    instant, with coverage radius ``radius`` (m) over a cell of radius ``rho`` (m)."""
    need, witness = covering_radius(centres, rho)
    slack = radius - need
    return Certificate(slack >= CERT_MARGIN_M, slack, need, witness, "rigid rotation")


def ring_band(count: int, ring_radius: float, radius: float) -> tuple[float, float] | None:
    """Radial band [s_lo, s_hi] (m) that ``count`` equally spaced UAVs on a ring of radius
    ``ring_radius`` (m) cover at every rotation angle with coverage radius ``radius`` (m): the roots
    of s^2 - 2 s r cos(pi/n) + r^2 - R^2 = 0, s_lo possibly negative (the band then reaches the
    centre, s >= 0 being what lies on the ground); None where the ring covers no whole circle."""
    if count < 1:
        raise ValueError(f"a ring needs at least one UAV, got {count}")
    r, R = float(ring_radius), float(radius)
    cos = math.cos(math.pi / count)
    disc = R * R - r * r * (1.0 - cos * cos)
    if disc < 0 or r * cos + math.sqrt(disc) < 0:
        return None
    return r * cos - math.sqrt(disc), r * cos + math.sqrt(disc)


def _depth(s: float, bands: list[tuple[float, float]]) -> float:
    """How far in m the radius ``s`` lies inside the best of ``bands`` (negative: outside all)."""
    return max((min(s - lo, hi - s) for lo, hi in bands), default=-math.inf)


def rings_cover(rings: list[tuple[int, float]], radius: float, rho: float) -> Certificate:
    """Certificate for concentric rings ``[(count, ring radius m), ...]``, each rotating at any speed
    and direction: the union of :func:`ring_band` over the rings against [0, rho] (m).

    The slack is min over s in [0, rho] of the depth of s inside its best band, max_j min(s - lo_j,
    hi_j - s): every band could lose that much at both ends and the union would still cover
    (negative: some radius lies that far outside every band). The depth is a maximum of tents, so its
    minimum over [0, rho] is at 0, rho or where a rising side meets a falling one, s = (lo_a + hi_b)/2:
    evaluated there it is exact. The witness is (s, 0) for the radius s where the depth is least."""
    bands = [b for b in (ring_band(n, r, radius) for n, r in rings) if b is not None]
    cand = [0.0, float(rho)] + [0.5 * (lo + hi) for lo, _ in bands for _, hi in bands]
    cand = [c for c in cand if 0.0 <= c <= rho]
    depth = [_depth(c, bands) for c in cand]
    k = int(np.argmin(depth))
    slack = float(depth[k]) if bands else -math.inf
    return Certificate(
        slack >= CERT_MARGIN_M,
        slack,
        math.nan,
        (float(cand[k]), 0.0),
        "rings",
        tuple((float(a), float(b)) for a, b in bands),
    )


RING_RTOL = 1e-9
"""Relative tolerance in radius and spacing by which UAVs of one speed are read as one regular ring."""


def _regular_rings(xy: np.ndarray) -> list[tuple[int, float]] | None:
    """The UAVs at ``xy`` (n, 2) m split by radius into rings; each must be equally spaced in angle
    (its angles a rotation of 2 pi j / n_ring), else None."""
    r = np.hypot(xy[:, 0], xy[:, 1])
    order = np.argsort(r)
    rings: list[tuple[int, float]] = []
    start = 0
    while start < len(order):
        stop = start + 1
        while stop < len(order) and r[order[stop]] - r[order[start]] <= RING_RTOL * max(r[order[start]], 1.0):
            stop += 1
        members = order[start:stop]
        n, radius = len(members), float(r[members].mean())
        ang = np.sort(np.mod(np.arctan2(xy[members, 1], xy[members, 0]), 2 * math.pi))
        steps = np.diff(np.concatenate((ang, ang[:1] + 2 * math.pi)))
        if n > 1 and np.abs(steps - 2 * math.pi / n).max() > RING_RTOL * 2 * math.pi:
            return None
        rings.append((n, radius))
        start = stop
    return rings


def core_cover(outer: np.ndarray, inner_radii: np.ndarray, radius: float, rho: float) -> Certificate:
    """Certificate for a rigid rotation of the UAVs at ``outer`` (k, 2) m plus UAVs that circle the
    centre on their own radii ``inner_radii`` (m) at any speeds and phases: each of those stays within
    its radius of the centre, a fixed point of the rotation, so if the rotating UAVs together with
    UAVs *at* the centre cover the cell with a slack of at least the largest inner radius, every
    point is covered at every instant (1-Lipschitz: moving a disk by d changes the covering radius by
    at most d). Sufficient, not necessary; the slack reported is that slack less the largest radius."""
    inner = np.asarray(inner_radii, dtype=np.float64).reshape(-1)
    at_centre = np.concatenate((np.asarray(outer, dtype=np.float64).reshape(-1, 2), np.zeros((len(inner), 2))))
    need, witness = covering_radius(at_centre, rho)
    slack = radius - need - float(inner.max(initial=0.0))
    return Certificate(slack >= CERT_MARGIN_M, slack, need, witness, "rigid rotation with inner circles")


SINR_GRID = 32
"""Squares per side of the first tiling of [-rho, rho]^2 by :func:`sinr_static_cover`."""
SINR_DEPTH = 12
"""Halvings of a square that fails its bound before the cover is left not certified (32 * 2^12
squares per side: about 0.06 m at rho = 4000 m)."""
SINR_SQUARES = 1 << 20
"""The most squares one refinement step of :func:`sinr_static_cover` checks (beyond: not certified)."""
SINR_RTOL = 1e-9
"""Relative margin a square's bound must clear (float64 rounding of the SNR sums)."""


def _sinr_ratio(
    d_serve_sq: np.ndarray, d_int_sq: np.ndarray, mates: np.ndarray, gamma0: float, gamma: float, h2: float
) -> np.ndarray:
    """SNR_s / (gamma (1 + I)) per (item, server): the server's squared distance ``d_serve_sq``
    (S, N) in m^2, every UAV's ``d_int_sq`` (S, N) for the interference, ``mates`` (N, N) bool (the
    other UAVs on each UAV's channel)."""
    snr_int = gamma0 / (h2 + d_int_sq)
    interference = snr_int @ mates.T.astype(np.float64)  # (S, N): sum over each server's co-channel UAVs
    return (gamma0 / (h2 + d_serve_sq)) / (gamma * (1.0 + interference))


def sinr_static_cover(
    centres: np.ndarray, labels: Sequence[int], gamma0: float, gamma: float, H: float, rho: float
) -> Certificate:
    """Certificate for a rigidly rotating formation at ``centres`` (N, 2) m on channels ``labels``
    (N,), coverage by the nearest UAV's SINR >= ``gamma`` (linear) with SNR = ``gamma0`` / (``H``^2 + d^2)
    over the cell of radius ``rho`` m (module docstring): squares of :data:`SINR_GRID` per side, each
    failing one split in four, up to :data:`SINR_DEPTH` times."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    lab = np.asarray(labels)
    mates = (lab[:, None] == lab[None, :]) & ~np.eye(len(c), dtype=bool)
    h2 = float(H) ** 2
    side = 2.0 * rho / SINR_GRID
    ij = (np.arange(SINR_GRID) + 0.5) * side - rho
    sq = np.stack(np.meshgrid(ij, ij, indexing="ij"), -1).reshape(-1, 2)
    least = math.inf  # the least bound of a square that passed
    for level in range(SINR_DEPTH + 1):
        a = 0.5 * side
        near = np.maximum(np.abs(sq) - a, 0.0)
        sq = sq[(near**2).sum(-1) <= rho * rho]  # squares that meet the cell
        off = np.abs(sq[:, None, :] - c[None, :, :])  # (S, N, 2)
        d_min = (np.maximum(off - a, 0.0) ** 2).sum(-1)
        d_max = ((off + a) ** 2).sum(-1)
        server = d_min <= d_max.min(-1, keepdims=True)  # may be the nearest somewhere in the square
        ratio = np.where(server, _sinr_ratio(d_max, d_min, mates, gamma0, gamma, h2), np.inf)
        bound = ratio.min(-1)
        ok = bound >= 1.0 + SINR_RTOL
        if ok.any():
            least = min(least, float(bound[ok].min()))
        bad = sq[~ok]
        if len(bad) == 0:
            return Certificate(
                True, math.nan, math.nan, (0.0, 0.0), "rigid rotation, SINR", (), 10.0 * math.log10(least)
            )
        held = _sinr_point(bad, c, mates, gamma0, gamma, h2, rho)
        k = int(np.argmin(held))
        if held[k] < 1.0 or level == SINR_DEPTH or 4 * len(bad) > SINR_SQUARES:
            p = _into_cell(bad[k : k + 1], rho)[0]
            return Certificate(
                False,
                math.nan,
                math.nan,
                (float(p[0]), float(p[1])),
                "rigid rotation, SINR",
                (),
                10.0 * math.log10(max(float(held[k]), 1e-300)),
            )
        side *= 0.5
        q = 0.5 * side
        sq = (bad[:, None, :] + np.array([[-q, -q], [-q, q], [q, -q], [q, q]])[None]).reshape(-1, 2)
    raise AssertionError("unreachable: the last level returns")


def _into_cell(points: np.ndarray, rho: float) -> np.ndarray:
    """``points`` (P, 2) m moved radially onto the cell of radius ``rho`` m where they lie outside."""
    norm = np.hypot(points[:, 0], points[:, 1])
    return points * np.minimum(1.0, rho / np.maximum(norm, 1e-300))[:, None]


def _sinr_point(
    points: np.ndarray, c: np.ndarray, mates: np.ndarray, gamma0: float, gamma: float, h2: float, rho: float
) -> np.ndarray:
    """SNR_s / (gamma (1 + I)) at ``points`` (moved into the cell) with s the nearest UAV (lowest
    index on a tie, as :mod:`uavrl.physics.interference`): below 1 is a hole."""
    p = _into_cell(points, rho)
    d = ((p[:, None, :] - c[None, :, :]) ** 2).sum(-1)
    s = np.argmin(d, -1)
    ratio = _sinr_ratio(d, d, mates, gamma0, gamma, h2)
    return ratio[np.arange(len(p)), s]


def certify(curve: object, params: object) -> Certificate | None:
    """The grid-free certificate of one design (1, D) of ``curve``, where one applies: every UAV
    circling the cell's centre (a family's ``circling``). On orthogonal channels (coverage iff the
    nearest UAV is within R): one speed and direction for all, :func:`static_cover` (exact); several,
    the best of :func:`rings_cover` (where each speed's UAVs form regular rings) and
    :func:`core_cover` (the most numerous speed's UAVs as the rigid rotation, the others as inner
    circles), both sufficient. On shared channels with a static assignment: one speed and direction
    for all, :func:`sinr_static_cover` (sufficient); rings at their own speeds change the SINR map as
    they turn (None). None where none applies (channels by proximity too)."""
    scenario = curve.scenario  # type: ignore[attr-defined]
    circling = getattr(curve, "circling", None)
    if circling is None or (scenario.reuse and scenario.assignment != "static"):
        return None
    got = circling(params)
    if got is None:
        return None
    xy, harmonic, sign = (x.numpy() for x in got)
    R, rho = scenario.coverage_radius, scenario.rho
    key = [(float(m), float(s)) for m, s in zip(harmonic, sign)]  # (laps per period, direction): a speed
    speeds = sorted(set(key), key=lambda k: (-key.count(k), k))
    if scenario.reuse:  # the SINR map turns with a rigid rotation only: rings at own speeds change it
        if len(speeds) != 1:
            return None
        return sinr_static_cover(xy, scenario.channels, scenario.gamma0, scenario.gamma_eff, scenario.H, rho)
    if len(speeds) == 1:
        return static_cover(xy, R, rho)
    found: list[Certificate] = []
    rings: list[tuple[int, float]] | None = []
    for m, s in speeds:
        group = _regular_rings(xy[(harmonic == m) & (sign == s)])
        if group is None:
            rings = None
            break
        rings += group
    if rings is not None:
        found.append(rings_cover(rings, R, rho))
    main = np.array([k == speeds[0] for k in key])
    found.append(core_cover(xy[main], np.hypot(xy[~main, 0], xy[~main, 1]), R, rho))
    return max(found, key=lambda c: (c.covered, c.slack_m))
