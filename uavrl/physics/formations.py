"""Formations: N UAVs circling the cell's centre, built to cover it at every instant at least power.

A *rigid rotation* places N UAVs at a static cover of the cell and turns it about the centre with one
angular velocity w: UAV i flies the circle of its radius r_i at speed v_i = w r_i, and the cell is
covered at every instant iff it is covered at t = 0 (:func:`uavrl.physics.certificate.static_cover`).
Its fleet-mean power is closed-form: on a steady circle V.A = 0 and |A| = v^2 / r, so eq. (8) is

    P(v, r) = c1 v^3 + (c2 / v) (1 + v^4 / (g^2 r^2))    (W)

and the mean over the UAVs is minimised over w alone (:func:`best_period`), within the flight limits
(v_min <= w r_i <= v_max, load factor sqrt(1 + (w^2 r_i / g)^2) <= load_max) where any w satisfies
them.

Covers are searched by construction (:func:`least_cover`): the minimax placement of N points over the
disk (the smallest radius of N equal disks that cover it) by a Lloyd-type iteration on a dense sample
of the disk (each UAV moved to the centre of the smallest circle enclosing the sample points nearest
to it), from ring-layered and random starts, the result measured exactly by
:func:`uavrl.physics.certificate.covering_radius`. It is a search: its radius is an upper bound on
the least covering radius r_N, compared with the published best covers in docs/planning.md.
"""

from __future__ import annotations

import math
import dataclasses
from dataclasses import dataclass

import numpy as np

from uavrl.physics.certificate import covering_radius
from uavrl.physics.scenario import Scenario


def circling_power(speed: np.ndarray | float, radius: np.ndarray | float, scenario: Scenario) -> np.ndarray:
    """Eq. (8) on a steady circle (W): c1 v^3 + c2 / v (1 + v^4 / (g^2 r^2)); ``speed`` in m/s,
    ``radius`` in m (broadcast)."""
    v, r = np.asarray(speed, dtype=np.float64), np.asarray(radius, dtype=np.float64)
    return scenario.c1 * v**3 + scenario.c2 / v * (1.0 + v**4 / (scenario.g**2 * r**2))


@dataclass(frozen=True)
class Period:
    """The common period of a rigid rotation: ``tau_s`` (s), the fleet-mean power ``power_w`` (W),
    whether every UAV is within the flight limits (``within``), and the speeds' range (m/s)."""

    tau_s: float
    power_w: float
    within: bool
    speed_min_mps: float
    speed_max_mps: float
    load_factor_max: float


def _fleet_power(omega: float, radii: np.ndarray, scenario: Scenario) -> float:
    return float(circling_power(omega * radii, radii, scenario).mean())


def best_period(
    radii: np.ndarray, scenario: Scenario, v_min: float = 3.0, v_max: float = 100.0, load_max: float = math.inf
) -> Period:
    """The angular velocity (as a period tau = 2 pi / w, s) of least fleet-mean power for UAVs circling
    at ``radii`` (m, each > 0), inside the flight limits where some w keeps every UAV within them
    (speeds [``v_min``, ``v_max``] m/s, load factor <= ``load_max``), else over all w (``within`` False)."""
    from scipy.optimize import minimize_scalar

    r = np.asarray(radii, dtype=np.float64)
    if (r <= 0).any():
        raise ValueError("best_period needs every radius > 0 m")
    lo, hi = v_min / r.min(), v_max / r.max()  # w keeping every speed within [v_min, v_max]
    if math.isfinite(load_max):  # n = sqrt(1 + (w^2 r / g)^2) <= load_max  <=>  w <= sqrt(g sqrt(n^2 - 1) / r)
        hi = min(hi, math.sqrt(scenario.g * math.sqrt(max(load_max**2 - 1.0, 0.0)) / r.max()))
    within = lo <= hi
    if not within:  # no common speed fits: the unconstrained optimum, reported as outside the limits
        lo, hi = 1e-6 / r.max(), 1e3 / r.min()
    res = minimize_scalar(
        lambda lw: _fleet_power(math.exp(lw), r, scenario),
        bounds=(math.log(lo), math.log(hi)),
        method="bounded",
        options={"xatol": 1e-10},
    )
    w = math.exp(float(res.x))
    for edge in (lo, hi):  # the bounded search stops short of an edge optimum
        if _fleet_power(edge, r, scenario) < _fleet_power(w, r, scenario):
            w = edge
    v = w * r
    return Period(
        2.0 * math.pi / w,
        _fleet_power(w, r, scenario),
        bool(within),
        float(v.min()),
        float(v.max()),
        float(np.sqrt(1.0 + (w * w * r / scenario.g) ** 2).max()),
    )


def _disk_sample(rho: float, per_side: int) -> np.ndarray:
    """A hexagonal lattice of the disk (about ``per_side`` points across) and a dense rim (m)."""
    h = 2.0 * rho / per_side
    ys = np.arange(-rho, rho + h, h * math.sqrt(3) / 2)
    pts = []
    for j, y in enumerate(ys):
        xs = np.arange(-rho, rho + h, h) + (0.5 * h if j % 2 else 0.0)
        pts.append(np.stack((xs, np.full_like(xs, y)), -1))
    p = np.concatenate(pts)
    p = p[np.hypot(p[:, 0], p[:, 1]) <= rho]
    m = int(4 * per_side * math.pi)
    th = np.arange(m) * 2 * math.pi / m
    return np.concatenate((p, rho * np.stack((np.cos(th), np.sin(th)), -1)))


def _enclosing_centre(p: np.ndarray, iters: int = 60) -> np.ndarray:
    """Centre of (nearly) the smallest circle enclosing points ``p`` (k, 2): Badoiu-Clarkson steps
    towards the farthest point, then the best of the iterates."""
    c = p.mean(0)
    best, best_r = c, np.inf
    for k in range(1, iters + 1):
        d = ((p - c) ** 2).sum(-1)
        far = int(np.argmax(d))
        if d[far] < best_r:
            best, best_r = c, d[far]
        c = c + (p[far] - c) / (k + 1)
    return best


def _starts(n: int, rho: float, count: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Starting placements: layered rings (a centre UAV or none, then rings of about 6, 12, ...),
    random splits into a centre group and two rings, and random points of the disk."""
    out = []
    for centre in (0, 1):
        rest, layers = n - centre, []
        k = 1
        while rest > 0:
            take = min(rest, 6 * k) if rest - 6 * k > 2 else rest
            layers.append(take)
            rest -= take
            k += 1
        pts = [np.zeros((centre, 2))]
        for j, m in enumerate(layers):
            rad = rho * (j + 0.5 + 0.5 * centre) / (len(layers) + 0.5 * centre)
            th = np.arange(m) * 2 * math.pi / m + rng.uniform(0, 2 * math.pi)
            pts.append(rad * np.stack((np.cos(th), np.sin(th)), -1))
        out.append(np.concatenate(pts))
    while len(out) < count - count // 3 and n >= 4:  # random splits into a centre group and two rings
        centre = int(rng.integers(0, 3 if n >= 8 else 2))
        inner = int(rng.integers(1, max(2, (n - centre) // 2 + 1)))
        outer = n - centre - inner
        pts = [rng.normal(0.0, 0.05 * rho, (centre, 2))]
        for m, rad in ((inner, rng.uniform(0.25, 0.55)), (outer, rng.uniform(0.6, 0.9))):
            th = np.arange(m) * 2 * math.pi / max(m, 1) + rng.uniform(0, 2 * math.pi)
            pts.append(rho * rad * np.stack((np.cos(th), np.sin(th)), -1))
        out.append(np.concatenate(pts))
    while len(out) < count:
        r = rho * np.sqrt(rng.uniform(0, 1, n)) * 0.9
        a = rng.uniform(0, 2 * math.pi, n)
        out.append(np.stack((r * np.cos(a), r * np.sin(a)), -1))
    return out


def _lloyd(c: np.ndarray, sample: np.ndarray, iters: int) -> np.ndarray:
    """Minimax Lloyd: each centre to the enclosing centre of the sample points nearest to it."""
    for _ in range(iters):
        owner = ((sample[:, None, :] - c[None]) ** 2).sum(-1).argmin(-1)
        moved = c.copy()
        for i in range(len(c)):
            mine = sample[owner == i]
            if len(mine):
                moved[i] = _enclosing_centre(mine)
        if np.abs(moved - c).max() < 1e-9:
            break
        c = moved
    return c


def _candidates_torch(c, rho: float, tri, pairs):  # type: ignore[no-untyped-def]
    """The candidates of :func:`uavrl.physics.certificate._candidates` as differentiable functions of
    the centres ``c`` (n, 2) (torch, float64), and each one's distance to its nearest centre."""
    import torch

    eps = 1e-18
    pts = [-rho * c / torch.sqrt((c**2).sum(-1) + eps)[:, None]]
    if len(pairs):
        a, b = c[pairs[:, 0]], c[pairs[:, 1]]
        mid, d = 0.5 * (a + b), b - a
        u = torch.stack((-d[:, 1], d[:, 0]), -1) / torch.sqrt((d**2).sum(-1) + eps)[:, None]
        p, q = (mid * u).sum(-1), (mid**2).sum(-1) - rho**2
        disc = p * p - q
        root = torch.sqrt(torch.clamp(disc, min=eps))
        for t in (-p + root, -p - root):
            pts.append((mid + t[:, None] * u)[disc > 0])
    if len(tri):
        a, b, e = c[tri[:, 0]], c[tri[:, 1]], c[tri[:, 2]]
        ba, ea = b - a, e - a
        den = 2.0 * (ba[:, 0] * ea[:, 1] - ba[:, 1] * ea[:, 0])
        ok = den.abs() > 1e-12 * rho * rho
        den = torch.where(ok, den, torch.ones_like(den))
        b2, e2 = (ba**2).sum(-1), (ea**2).sum(-1)
        pts.append(
            (a + torch.stack(((ea[:, 1] * b2 - ba[:, 1] * e2) / den, (ba[:, 0] * e2 - ea[:, 0] * b2) / den), -1))[ok]
        )
    allp = torch.cat(pts)
    allp = allp[(allp**2).sum(-1) <= rho * rho * (1.0 + 1e-9)]
    return torch.sqrt(((allp[:, None, :] - c[None]) ** 2).sum(-1) + eps).min(-1).values


def polish(centres: np.ndarray, rho: float, steps: int = 600, lr: float = 3e-3) -> np.ndarray:
    """Descend the covering radius of ``centres`` (n, 2) m from where they are: Adam on a softened
    maximum (log-sum-exp at a temperature falling from 2 % to 0.03 % of rho) of the exact candidates'
    distances, each UAV kept inside the cell; returns the iterate of least exact covering radius."""
    import torch
    from itertools import combinations

    n = len(centres)
    tri = torch.tensor(list(combinations(range(n), 3)), dtype=torch.long).reshape(-1, 3)
    pairs = torch.tensor(list(combinations(range(n), 2)), dtype=torch.long).reshape(-1, 2)
    c = torch.tensor(np.asarray(centres, dtype=np.float64) / rho, requires_grad=True)
    opt = torch.optim.Adam([c], lr=lr)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda k: 0.05 ** (k / steps))
    best, best_f = np.asarray(centres, dtype=np.float64), covering_radius(centres, rho)[0]
    for k in range(steps):
        temp = 0.02 * (0.0003 / 0.02) ** (k / steps)
        loss = temp * torch.logsumexp(_candidates_torch(c, 1.0, tri, pairs) / temp, 0)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        with torch.no_grad():
            norm = torch.sqrt((c**2).sum(-1))
            c[:] = torch.where((norm > 1.0)[:, None], c / norm[:, None], c)
        if k % 5 == 0 or k == steps - 1:
            now = c.detach().numpy() * rho
            f = covering_radius(now, rho)[0]
            if f < best_f:
                best, best_f = now.copy(), f
    return best


@dataclass(frozen=True)
class Cover:
    """A placement of ``centres`` (N, 2) in m covering the cell of radius ``rho`` with disks of
    ``radius_m`` (its exact covering radius), and that radius over rho (``ratio``)."""

    centres: np.ndarray
    radius_m: float
    rho: float

    @property
    def ratio(self) -> float:
        return self.radius_m / self.rho


def least_cover(
    n: int, rho: float = 1.0, starts: int = 8, iters: int = 100, seed: int = 0, per_side: int = 60, polished: int = 2
) -> Cover:
    """The smallest covering radius found for ``n`` UAVs over a cell of radius ``rho`` (m): ``starts``
    minimax-Lloyd runs (:func:`_lloyd`, ``iters`` each, on a sample of about ``per_side`` points
    across), the ``polished`` best of them descended further on the exact candidates (:func:`polish`),
    each measured exactly (:func:`covering_radius`). A search result: an upper bound on r_N rho."""
    if n < 1:
        raise ValueError(f"least_cover needs n >= 1, got {n}")
    if n <= 2:  # one or two disks need the cell's own radius: one UAV at the centre (or both)
        return Cover(np.zeros((n, 2)), float(rho), float(rho))
    rng = np.random.default_rng(seed)
    sample = _disk_sample(rho, per_side)
    found = []
    for c0 in _starts(n, rho, starts, rng):
        c = _lloyd(c0, sample, iters)
        found.append((covering_radius(c, rho)[0], c))
    found.sort(key=lambda x: x[0])
    best: Cover | None = None
    for _, c in found[:polished]:
        c = polish(c, rho)
        need = covering_radius(c, rho)[0]
        if best is None or need < best.radius_m:
            best = Cover(c, need, float(rho))
    assert best is not None
    return best


COVERS_FILE = "covers.json"
"""The shipped covers (``uavrl/data/covers.json``): for each N, the best placement :func:`least_cover`
found over the unit disk, written by ``python -m uavrl.physics.formations`` and read by
:func:`shipped_cover`, whose radius is always recomputed exactly (the file is never trusted)."""


def shipped_cover(n: int, rho: float = 1.0) -> Cover | None:
    """The shipped cover of ``n`` UAVs scaled to a cell of radius ``rho`` (m), with its covering
    radius recomputed (:func:`covering_radius`); None where the file has no cover for ``n``."""
    import json
    from importlib import resources

    text = resources.files("uavrl.data").joinpath(COVERS_FILE).read_text()
    entry = json.loads(text)["covers"].get(str(n))
    if entry is None:
        return None
    c = np.asarray(entry["centres"], dtype=np.float64).reshape(n, 2) * rho
    return Cover(c, covering_radius(c, rho)[0], float(rho))


def main(argv: list[str] | None = None) -> int:
    """``python -m uavrl.physics.formations N1 N2 ... --out FILE``: search covers of the unit disk and
    merge them into FILE (an entry is replaced only by a smaller covering radius; the shipped one is
    ``uavrl/data/covers.json``). ``--table DB ...``: the fewest-UAV table; ``--command DB``: the
    evaluate command of the fewest formation. Bad input: one line on stderr, exit 2."""
    import argparse
    import sys

    from uavrl.core.errors import ConfigError

    ap = argparse.ArgumentParser(prog="python -m uavrl.physics.formations", description=main.__doc__)
    ap.add_argument("n", type=int, nargs="*", help="fleet sizes (1 .. 64) to search covers for")
    ap.add_argument(
        "--table",
        type=float,
        nargs="+",
        metavar="DB",
        help="print the fewest-UAV table (Table 1's cell) for these SNR thresholds in dB",
    )
    ap.add_argument(
        "--command",
        type=float,
        metavar="DB",
        help="print the uavrl.evaluate command of the fewest formation at this SNR threshold (dB)",
    )
    ap.add_argument("--out", help="the covers file the searched covers are merged into")
    ap.add_argument("--starts", type=int, default=12, help="starting placements per fleet size (1 .. 1000)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if not (a.n or a.table or a.command is not None):
        ap.error("nothing to do: give fleet sizes with --out FILE, --table DB ... or --command DB")
    if a.n and not a.out:
        ap.error("searching covers needs --out FILE (the file the covers are merged into)")
    bad = [n for n in a.n if not 1 <= n <= 64]
    if bad or not 1 <= a.starts <= 1000:
        ap.error(f"fleet size {bad[0]}: allowed 1 .. 64" if bad else f"--starts={a.starts}: allowed 1 .. 1000")
    try:
        if a.table:
            print(fleet_table(a.table))
        if a.command is not None:
            print(evaluate_command(Scenario(gamma_db=a.command)))
        if a.n:
            _search_into(a.n, a.out, a.starts, a.seed)
    except (ConfigError, ValueError, OSError) as e:
        print(f"{ap.prog}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{ap.prog}: interrupted; the covers merged so far are kept", file=sys.stderr)
        return 130
    return 0


def _search_into(sizes: list[int], out_file: str, starts: int, seed: int) -> None:
    """Search a cover for each of ``sizes`` and merge it into ``out_file`` (atomically, per size)."""
    import json
    import os
    import tempfile
    import time
    from pathlib import Path

    out = Path(out_file)
    for n in sizes:
        t0 = time.time()
        cover = least_cover(n, starts=starts, seed=seed, polished=3)
        data = json.loads(out.read_text()) if out.exists() else {"covers": {}}
        old = data["covers"].get(str(n))
        if old is None or cover.ratio < old["ratio"]:
            data["covers"][str(n)] = {"ratio": cover.ratio, "centres": [[float(x), float(y)] for x, y in cover.centres]}
            fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", dir=out.parent or ".")
            with os.fdopen(fd, "w") as f:
                f.write(json.dumps(data, indent=1, sort_keys=True) + "\n")
            os.replace(tmp, out)
        print(f"N={n}: {cover.ratio:.6f} rho ({time.time() - t0:.0f} s)", flush=True)


@dataclass(frozen=True)
class Formation:
    """UAVs circling the cell's centre: positions at t = 0 (N, 2) in m, each UAV's laps per period
    ``harmonic`` (N,), the common period ``tau_s`` (s); its grid-free certificate (``kind``, ``slack_m``),
    fleet-mean power ``power_w`` (W, closed form) and whether every UAV is within the flight limits."""

    centres: np.ndarray
    harmonic: np.ndarray
    tau_s: float
    kind: str
    slack_m: float
    power_w: float
    within: bool
    speed_min_mps: float
    speed_max_mps: float
    load_factor_max: float


def flown(
    centres: np.ndarray,
    harmonic: np.ndarray,
    tau_s: float,
    scenario: Scenario,
    kind: str,
    slack_m: float,
    v_min: float,
    v_max: float,
    load_max: float,
) -> Formation:
    """The :class:`Formation` of UAVs at ``centres`` (m) flying ``harmonic`` laps per ``tau_s`` (s)
    anticlockwise: speeds 2 pi m r / tau, power by :func:`circling_power`, limits checked per UAV."""
    r = np.hypot(centres[:, 0], centres[:, 1])
    v = 2.0 * math.pi * harmonic * r / tau_s
    load = np.sqrt(1.0 + (v * v / r / scenario.g) ** 2)
    within = bool(((v >= v_min * (1 - 1e-9)) & (v <= v_max * (1 + 1e-9)) & (load <= load_max * (1 + 1e-9))).all())
    return Formation(
        centres,
        harmonic,
        float(tau_s),
        kind,
        float(slack_m),
        float(circling_power(v, r, scenario).mean()),
        within,
        float(v.min()),
        float(v.max()),
        float(load.max()),
    )


RING_INNER = (1, 2, 3)
"""UAVs on the inner ring of :func:`ring_designs` (each below N; the rest fly the outer ring)."""
RING_INNER_RADII = (0.0125, 0.1, 0.2, 0.35)
"""Inner-ring radii of :func:`ring_designs`, fractions of the cell radius rho."""
RING_OUTER_RADII = (0.5, 0.6, 0.7, 0.8, 0.9)
"""Outer-ring radii of :func:`ring_designs`, fractions of rho."""
RING_LAPS = (1, 2, 3, 4, 5, 6)
"""Laps of the inner ring per lap of the outer (1: the two turn rigidly together)."""
RING_SPEEDS_MPS = (25.0, 30.0, 40.0)
"""Outer-ring speeds (m/s) of :func:`ring_designs`: about the level-flight optimum (30.05 m/s with
Table 1's airframe) and either side of it; the period is tau = 2 pi r_out / v."""


def ring_designs(n: int, rho: float) -> np.ndarray:
    """Two concentric rings of equally spaced UAVs circling the centre anticlockwise, as designs of
    the formation family with ``curve.per_uav=[r,turns,theta]`` (rows (M, 3n + 1): the n radii in m,
    the n laps per period, the n angles at t = 0 in rad, the period tau in s). For every inner count
    k of :data:`RING_INNER` below ``n``, inner and outer radius (:data:`RING_INNER_RADII`,
    :data:`RING_OUTER_RADII` times ``rho`` m), inner laps per outer lap (:data:`RING_LAPS`) and outer
    speed (:data:`RING_SPEEDS_MPS`): k UAVs at 2 pi j / k on the inner ring, n - k midway between
    the outer ring's equal spacing (angle 2 pi (j + 1/2) / (n - k)), the outer ring one lap per tau.
    Where the inner ring laps faster the rings' relative angle turns, so holes open and close: what
    a cap T_max > 0 may allow at near-floor speeds. One UAV has no second ring: no design, (0, 4)."""
    if n < 2:
        return np.zeros((0, 3 * max(n, 0) + 1))
    rows = []
    for k in (c for c in RING_INNER if c < n):
        theta = [2.0 * math.pi * j / k for j in range(k)] + [2.0 * math.pi * (j + 0.5) / (n - k) for j in range(n - k)]
        for f_in in RING_INNER_RADII:
            for f_out in RING_OUTER_RADII:
                r_in, r_out = f_in * rho, f_out * rho
                for laps in RING_LAPS:
                    for v in RING_SPEEDS_MPS:
                        rows.append(
                            [r_in] * k
                            + [r_out] * (n - k)
                            + [float(laps)] * k
                            + [1.0] * (n - k)
                            + theta
                            + [2.0 * math.pi * r_out / v]
                        )
    return np.asarray(rows, dtype=np.float64)


def circles_command(
    centres: np.ndarray, laps: np.ndarray, tau_s: float, scenario_words: str, extra: tuple[str, ...] = ()
) -> str:
    """The ``python -m uavrl.evaluate`` command (curve=fourier) that flies UAV i from ``centres[i]``
    (m, at t = 0) around the cell's centre ``laps[i]`` times per ``tau_s`` s (a whole number, its sign
    the direction: + anticlockwise), with ``scenario_words`` (`` scenario.N=...``, each word led by a
    space) and ``extra`` overrides, each quoted for a POSIX shell. Every value in full (repr)."""
    import shlex

    k = int(np.abs(laps).max())
    coef: list[float] = []
    for (x, y), m in zip(centres, laps):
        m = int(m)
        terms = [0.0] * (4 * k)
        s = 1.0 if m > 0 else -1.0  # x = x0 cos(s w t) - y0 sin(s w t), y = y0 cos(s w t) + x0 sin(s w t)
        terms[4 * (abs(m) - 1) : 4 * abs(m)] = [float(x), float(-s * y), float(y), float(s * x)]  # ax, bx, ay, by
        coef += terms
    n = len(centres)
    tail = "".join(f" {shlex.quote(a)}" for a in extra)
    return (
        f"python -m uavrl.evaluate curve=fourier curve.harmonics={k}{scenario_words} "
        f"'curve.center=[{','.join(['0'] * 2 * n)}]' "
        f"'curve.coef=[{','.join(repr(v) for v in coef)}]' curve.tau={tau_s!r}{tail}"
    )


@dataclass(frozen=True)
class FleetAnswer:
    """How many UAVs keep every point of the cell covered at every instant (worst T_max = 0 over the
    continuum cell, orthogonal channels), as far as the proven bounds and the shipped covers tell.

    ``lower``: no fleet smaller than this can (a proven r_N for N <= 7, the area bound beyond: certified);
    ``found``: the fewest UAVs whose shipped cover, flown as a formation, is certified
    (:mod:`uavrl.physics.certificate`), None where none up to ``n_max`` is; ``exact``: lower == found;
    ``formation`` the cheapest certified way found to fly it."""

    lower: int | None
    found: int | None
    coverage_radius_m: float
    n_max: int
    formation: Formation | None = None

    @property
    def exact(self) -> bool:
        return self.found is not None and self.lower == self.found


def fewest_lower_bound(ratio: float, n_max: int) -> int | None:
    """The least N (<= ``n_max``) that the proven covering radii and the area bound do not exclude for
    disks of ``ratio`` = R / rho (:func:`uavrl.physics.bounds.covering_ratio`, with its rounding margin)."""
    from uavrl.physics.bounds import COVER_RTOL, covering_ratio

    for n in range(1, n_max + 1):
        if not ratio < covering_ratio(n)[0] * (1.0 - COVER_RTOL):
            return n
    return None


def _common_floor(radii: np.ndarray, v_min: float, v_max: float, load_max: float, g: float) -> float:
    """The least radius (m) at which a UAV can share one angular velocity with UAVs out to
    max(``radii``) within the flight limits: v_min / w_max, w_max = min(v_max / r_max,
    sqrt(g sqrt(n^2 - 1) / r_max))."""
    r_max = float(np.max(radii))
    w_max = v_max / r_max
    if math.isfinite(load_max):
        w_max = min(w_max, math.sqrt(g * math.sqrt(max(load_max**2 - 1.0, 0.0)) / r_max))
    return v_min / w_max


MAX_LAPS = 16
"""The most laps per period an inner circle flies: the most a printed design states
(``curve=fourier``'s ``curve.harmonics`` and ``curve=formation``'s turns stop at 16), so that every
formation found pastes back into ``python -m uavrl.evaluate``."""
KNIFE_EDGE = 2.5
"""Where a formation's radius is set by the slack it spends (inner circles, a ring replacing UAVs at
the centre), it leaves this many :data:`~uavrl.physics.certificate.CERT_MARGIN_M` of slack (2.5 mm),
not one: a slack of exactly the margin is a knife edge that the rounding of a design printed and
read back (its positions through cos and sin) can tip below the margin, and a slack of exactly two
prints, rounded down to the mm, as 1 mm. At 2.5 mm the pasted design certifies with at least the
printed 0.002 m."""


def _ways_to_fly(cover: Cover, scenario: Scenario, limits: tuple[float, float, float]) -> list[Formation]:
    """Certified formations from one static cover: (a) a rigid rotation at the period of least power,
    UAVs closer in than a common speed allows moved out to the floor where the slack pays for it;
    (b) the UAVs inside that floor instead near the centre on their own inner circles (as wide as the
    slack allows less :data:`KNIFE_EDGE` margins, up to the least turn radius at the level-flight
    speed), a whole number of laps per period (at most :data:`MAX_LAPS`). A cover with every UAV at the centre (N <= 2) is
    flown as one ring of radius R - rho less those margins."""
    from uavrl.physics.certificate import CERT_MARGIN_M, core_cover, static_cover

    v_min, v_max, load_max = limits
    R, rho = scenario.coverage_radius, scenario.rho
    c = cover.centres.copy()
    r = np.hypot(c[:, 0], c[:, 1])
    out: list[Formation] = []
    if not r.any():  # every UAV at the centre (N <= 2, R >= rho): one ring as wide as the slack allows
        ring = R - cover.radius_m - KNIFE_EDGE * CERT_MARGIN_M
        if ring <= 0:
            return out
        ang = 2 * math.pi * np.arange(len(c)) / len(c)
        c = ring * np.stack((np.cos(ang), np.sin(ang)), -1)
        cert = static_cover(c, R, rho)
        if cert.covered:
            p = best_period(np.full(len(c), ring), scenario, v_min, v_max, load_max)
            out.append(flown(c, np.ones(len(c), dtype=np.int64), p.tau_s, scenario, cert.kind, cert.slack_m, *limits))
        return out
    floor = _common_floor(r, v_min, v_max, load_max, scenario.g)
    slack = R - cover.radius_m
    unit = np.where((r > 0)[:, None], c / np.where(r > 0, r, 1.0)[:, None], np.array([[1.0, 0.0]]))
    lifted = np.where((r < floor)[:, None], floor * unit, c) if (floor - r).max() < slack - CERT_MARGIN_M else c
    lifted = np.where((np.hypot(lifted[:, 0], lifted[:, 1]) == 0)[:, None], np.array([[1.0, 0.0]]), lifted)
    cert = static_cover(lifted, R, rho)
    if cert.covered:
        p = best_period(np.hypot(lifted[:, 0], lifted[:, 1]), scenario, v_min, v_max, load_max)
        out.append(flown(lifted, np.ones(len(c), dtype=np.int64), p.tau_s, scenario, cert.kind, cert.slack_m, *limits))
    inner = r < floor
    if inner.any() and not inner.all():
        outer = c[~inner]
        k = int(inner.sum())
        room = core_cover(outer, np.zeros(k), R, rho).slack_m - KNIFE_EDGE * CERT_MARGIN_M
        v_star = (scenario.c2 / (3.0 * scenario.c1)) ** 0.25
        turn = v_star**2 / (scenario.g * math.sqrt(max(load_max**2 - 1.0, 1e-12)))
        r0 = min(room, turn)
        if r0 > 0:
            p = best_period(np.hypot(outer[:, 0], outer[:, 1]), scenario, v_min, v_max, load_max)
            own = best_period(np.array([r0]), scenario, v_min, v_max, load_max)
            m = min(max(1, round(p.tau_s / own.tau_s)), MAX_LAPS)
            centres = c.copy()
            ang = 2 * math.pi * np.arange(k) / k
            centres[inner] = r0 * np.stack((np.cos(ang), np.sin(ang)), -1)
            harmonic = np.where(inner, m, 1).astype(np.int64)
            cert = core_cover(outer, np.full(k, r0), R, rho)
            if cert.covered:
                out.append(flown(centres, harmonic, p.tau_s, scenario, cert.kind, cert.slack_m, *limits))
    return out


def fewest_uavs(
    scenario: Scenario, n_max: int = 30, v_min: float = 3.0, v_max: float = 100.0, load_max: float = 1.1224
) -> FleetAnswer:
    """The fewest UAVs for worst T_max = 0 over the cell of ``scenario`` (its R and rho; N is ignored):
    the proven lower bound and the fewest shipped cover that certifies as a formation, flown the
    cheapest certified way found (:func:`_ways_to_fly`; within the flight limits preferred)."""
    R, rho = scenario.coverage_radius, scenario.rho
    lower = fewest_lower_bound(R / rho, n_max)
    if lower is None:
        return FleetAnswer(None, None, R, n_max)
    for n in range(lower, n_max + 1):
        f = formation_of(n, scenario, v_min, v_max, load_max)
        if f is not None:
            return FleetAnswer(lower, n, R, n_max, f)
    return FleetAnswer(lower, None, R, n_max)


def formation_of(
    n: int, scenario: Scenario, v_min: float = 3.0, v_max: float = 100.0, load_max: float = 1.1224
) -> Formation | None:
    """The shipped cover of ``n`` UAVs (:func:`shipped_cover`) over ``scenario``'s cell, flown the
    cheapest certified way found (:func:`_ways_to_fly`: within the flight limits, speeds
    [``v_min``, ``v_max``] m/s and load factor <= ``load_max``, preferred, then least fleet-mean power
    in W); None where the file has no cover for ``n`` or no way of flying it certifies at
    ``scenario``'s coverage radius (worst T_max = 0 over the continuum cell, own channels)."""
    cover = shipped_cover(n, scenario.rho)
    if cover is None:
        return None
    limits = (v_min, v_max, load_max)
    ways = _ways_to_fly(cover, scenario, limits)
    ring = widest_ring(n, scenario)
    if ring is not None:  # the least radius is not the least power: a wider regular ring flies closer to v*
        ways += _ways_to_fly(ring, scenario, limits)
    return min(ways, key=lambda f: (not f.within, f.power_w)) if ways else None


def widest_ring(n: int, scenario: Scenario) -> Cover | None:
    """The regular ring of ``n`` UAVs at the largest radius that covers ``scenario``'s cell
    (:func:`ring_optimum`: power falls with the radius at every speed), as a static cover; None for
    n < 2 or where no ring of ``n`` covers the cell."""
    if n < 2:
        return None
    best = ring_optimum(dataclasses.replace(scenario, N=n))
    if best is None:
        return None
    ang = 2.0 * math.pi * np.arange(n) / n
    c = best.radius_m * np.stack((np.cos(ang), np.sin(ang)), -1)
    return Cover(c, covering_radius(c, scenario.rho)[0], float(scenario.rho))


def evaluate_command(scenario: Scenario, n_max: int = 30) -> str:
    """The ``python -m uavrl.evaluate`` command (curve=fourier, every UAV circling the centre
    anticlockwise at its harmonic of the common period) of the fewest certified formation for
    ``scenario``'s cell; values printed in full (repr), so the pasted command is that formation."""
    f = fewest_uavs(scenario, n_max).formation
    if f is None:
        raise ValueError(f"no certified formation of up to {n_max} UAVs for gamma = {scenario.gamma_db:g} dB")
    return formation_command(f, scenario)


def formation_command(f: Formation, scenario: Scenario, extra: tuple[str, ...] = ()) -> str:
    """The ``python -m uavrl.evaluate`` command that flies formation ``f`` in ``scenario``'s cell
    (:func:`circles_command`: curve=fourier, every UAV circling the centre anticlockwise at its
    harmonic of the common period; N, gamma_db and, where they are not the defaults', rho and H as
    ``scenario.*``), then ``extra`` overrides (the caller's other physics, e.g. ``flight.v_min=5``).
    Every value is printed in full (repr), so the pasted command is that formation to the bit."""
    default = Scenario()
    cell = "".join(
        f" scenario.{name}={getattr(scenario, name)!r}"
        for name in ("rho", "H")
        if getattr(scenario, name) != getattr(default, name)
    )
    words = f" scenario.N={len(f.centres)} scenario.gamma_db={scenario.gamma_db!r}{cell}"
    return circles_command(f.centres, f.harmonic, f.tau_s, words, extra)


def fleet_table(thresholds_db: list[float], n_max: int = 30) -> str:
    """The fewest-UAV table (markdown) for Table 1's cell at each SNR threshold (dB): R, the proven
    lower bound, the fewest certified formation, how it flies and its least power."""
    rows = [
        "| γ (dB) | R (m) | R/ρ | lower bound (certified) | fewest found (certified) | exact | formation | "
        "slack (m) | power (W) | τ (s) | speeds (m/s) | within limits |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for g in thresholds_db:
        s = Scenario(gamma_db=g)
        a = fewest_uavs(s, n_max)
        low = "—" if a.lower is None else str(a.lower)
        f = a.formation
        if f is None:
            rows.append(
                f"| {g:g} | {a.coverage_radius_m:.1f} | {a.coverage_radius_m / s.rho:.4f} | {low} | "
                f"none ≤ {n_max} | no | | | | | | |"
            )
            continue
        rows.append(
            f"| {g:g} | {a.coverage_radius_m:.1f} | {a.coverage_radius_m / s.rho:.4f} | {low} | {a.found} | "
            f"{'yes' if a.exact else 'no'} | {f.kind} | {math.floor(f.slack_m * 1000) / 1000:.3f} | "
            f"{f.power_w:.2f} | {f.tau_s:.1f} | {f.speed_min_mps:.1f}–{f.speed_max_mps:.1f} | "
            f"{'yes' if f.within else 'no'} |"
        )
    return "\n".join(rows)


@dataclass(frozen=True)
class RingOptimum:
    """The least power of one regular ring of N UAVs rotating rigidly about the centre (radius r,
    period tau, ``turns`` laps per period) subject to full coverage (worst T_max = 0 over the
    continuum cell, own channels), within a box of r and tau (:func:`ring_optimum`).

    ``radius_low_m`` .. ``radius_high_m``: the radii (m) at which the ring covers the cell;
    ``infimum_w``: the least power (W) over them, at ``radius_high_m``; ``radius_m``, ``tau_s``,
    ``speed_mps``, ``power_w``: the design that certifies (``radius_high_m`` less
    :data:`KNIFE_EDGE` certificate margins) at its best period, and its power."""

    radius_low_m: float
    radius_high_m: float
    infimum_w: float
    radius_m: float
    tau_s: float
    speed_mps: float
    power_w: float


def ring_speed(radius: float, scenario: Scenario) -> float:
    """The speed (m/s) of least circling power on a circle of ``radius`` m: d/dv of
    c1 v^3 + c2 / v + c2 v^3 / (g^2 r^2) vanishes at v^4 = c2 / (3 (c1 + c2 / (g^2 r^2)))."""
    return (scenario.c2 / (3.0 * (scenario.c1 + scenario.c2 / (scenario.g * radius) ** 2))) ** 0.25


def ring_optimum(
    scenario: Scenario,
    turns: float = 1.0,
    r_box: tuple[float, float] = (0.0, math.inf),
    tau_box: tuple[float, float] = (0.0, math.inf),
) -> RingOptimum | None:
    """The certified optimum of one regular ring of ``scenario.N`` UAVs (``turns`` laps per tau),
    r in ``r_box`` (m) and tau in ``tau_box`` (s); None where no radius of the box covers the cell.

    Coverage: the farthest point of the cell from a regular ring of n at radius r is the centre
    (distance r) or the rim midway between two UAVs (distance sqrt(rho^2 + r^2 - 2 rho r cos(pi/n)));
    every other candidate of :func:`uavrl.physics.certificate.covering_radius` is nearer a UAV. So the
    ring covers iff r <= R and rho cos(pi/n) - s <= r <= rho cos(pi/n) + s, s = sqrt(R^2 - rho^2
    sin^2(pi/n)) (no radius where R < rho sin(pi/n)). Power: every UAV flies the same steady circle,
    c1 v^3 + (c2/v)(1 + v^4/(g^2 r^2)), which falls with r at every v: the optimum is the largest
    covering radius, at the speed of :func:`ring_speed` (the power is convex in v, so a box on tau
    clips it), tau = 2 pi |turns| r / v."""
    n, R, rho = scenario.N, scenario.coverage_radius, scenario.rho
    if n < 2:
        raise ValueError("ring_optimum needs a ring of N >= 2 UAVs")
    half = math.pi / n
    reach = R * R - (rho * math.sin(half)) ** 2
    if reach < 0:
        return None
    low = max(rho * math.cos(half) - math.sqrt(reach), r_box[0])
    high = min(R, rho * math.cos(half) + math.sqrt(reach), r_box[1], rho)
    from uavrl.physics.certificate import CERT_MARGIN_M

    r = high - KNIFE_EDGE * CERT_MARGIN_M
    if r < low or r <= 0:
        return None

    def best(radius: float) -> tuple[float, float]:
        lap = 2.0 * math.pi * abs(turns) * radius  # m flown per tau
        v = min(max(ring_speed(radius, scenario), lap / tau_box[1]), lap / tau_box[0] if tau_box[0] > 0 else math.inf)
        return v, float(circling_power(v, radius, scenario))

    v, p = best(r)
    return RingOptimum(low, high, best(high)[1], r, 2.0 * math.pi * abs(turns) * r / v, v, p)


if __name__ == "__main__":
    raise SystemExit(main())
