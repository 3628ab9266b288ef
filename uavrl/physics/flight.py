"""Fixed-wing flight limits (``flight.*``): speed, load factor and position, per design.

A fixed-wing UAV cannot hover, cannot exceed its top speed and cannot turn arbitrarily tightly.
Over one period of each design's motion (``Curve.period``), sampled at the midpoints
t = (j + 1/2) dt of ``flight.dt`` steps, every UAV's state is read from the family's exact
derivatives (:meth:`~uavrl.physics.curves.base.Curve.kinematics`) and checked against:

* speed: ``flight.v_min`` <= |V| <= ``flight.v_max`` (m/s);
* load factor of a level turn: n = sqrt(1 + (a_n/g)^2) <= ``flight.load_max``, with the normal
  acceleration a_n = |V x A| / |V| (m/s^2) (the lift L = n W that keeps the turn level);
* position: inside the cell, |Q| <= ``scenario.rho`` (m).

Where the family names the corners of its motion the samples that decide these numbers are found
and read (:func:`searched_envelope`, a few thousand a design); otherwise every sample is
(:func:`sampled_envelope`, the reference): the same numbers either way.

Defaults follow the numerical examples of Zeng & Zhang, "Energy-efficient UAV communication with
trajectory optimization", IEEE Trans. Wireless Commun. 16(6), 2017, whose propulsion model eq. (6)
is the paper's: v_min = 3 m/s, v_max = 100 m/s and an acceleration of at most 5 m/s^2, here applied
to the normal acceleration with Table 1's g = 9.81 m/s^2, n_max = sqrt(1 + (5/9.81)^2) = 1.1224
(docs/physics.md).

The paper's families impose no such limits (its spirals need unbounded speed at the centre), so
they are reported, not enforced, by default; ``flight.enforce=true`` makes them a constraint of
every problem (a design outside them is infeasible, :meth:`Evaluation.flight_feasible`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from uavrl.core.lazy import lazy_import
import uavrl.core.stop as stop
from uavrl.core.errors import ConfigError
from uavrl.physics.curves.base import Curve, Kinematics
from uavrl.physics.scenario import RIM_RTOL, Scenario
from uavrl.physics.threads import torch_threads, torch_threads_for
from uavrl.core.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

ZENG_ZHANG_ACCEL_MAX = 5.0
"""m/s^2: the acceleration limit of Zeng & Zhang (2017)'s numerical examples."""


@dataclass(frozen=True)
class FlightSpec(Settings):
    """``flight.*``: the fixed-wing limits every design is reported against, and whether they bind."""

    section = "flight"

    v_min: float = setting(3.0, doc="least airspeed a fixed wing holds (Zeng & Zhang 2017)", unit="m/s", ge=0.0)
    v_max: float = setting(100.0, doc="top airspeed (Zeng & Zhang 2017)", unit="m/s", gt=0.0)
    load_max: float = setting(
        round(math.sqrt(1.0 + (ZENG_ZHANG_ACCEL_MAX / Scenario.g) ** 2), 4),
        doc="largest load factor n = sqrt(1 + (a_n/g)^2) of a level turn (a_n <= 5 m/s^2)",
        ge=1.0,
    )
    dt: float = setting(
        0.1, doc="time between the samples of one period at which the limits are read", unit="s", gt=0.0
    )
    enforce: bool | None = setting(
        None,
        optional=True,
        doc="true: a design outside the limits is infeasible in every problem; "
        "null: the family's default (off for the paper's, on for the free-form one)",
    )

    def check(self) -> None:
        if not self.v_min < self.v_max:
            raise ConfigError(
                f"flight.v_min={self.v_min:g} is out of range: allowed < flight.v_max = {self.v_max:g} (m/s)"
            )


def resolve_enforce(curve: Curve, spec: FlightSpec) -> FlightSpec:
    """``flight.enforce: null`` made the family's default (``Curve.flight_limits``)."""
    if spec.enforce is None:
        return dataclasses.replace(spec, enforce=bool(type(curve).flight_limits))
    return spec


class FlightUnavailable(ConfigError):
    """The family gives positions only: no flight envelope (reported as such; ``flight.enforce`` refused)."""


def check_enforceable(curve: Curve, spec: FlightSpec) -> None:
    """``flight.enforce=true`` needs a family with derivatives: a ConfigError naming both keys otherwise."""
    if not spec.enforce:
        return
    kin = curve.kinematics(curve.default_design(), torch.tensor([0.5]), derivatives=True)
    if kin.vel is None or kin.acc is None:
        raise ConfigError(
            f"flight.enforce=true needs velocities and accelerations, and curve={curve.name} gives "
            "positions only: allowed flight.enforce=false"
        )


MAX_SAMPLES = 1_000_000
"""Samples of one period at most (``period / flight.dt``): about 2 s of work per design here."""


def check_flight_dt(curve: Curve, spec: FlightSpec, params: Tensor) -> None:
    """``flight.dt`` must leave at most :data:`MAX_SAMPLES` samples in the longest period of
    ``params`` (a ConfigError naming the key and the least step allowed)."""
    longest = float(curve.period(curve.complete(params).reshape(-1, curve.dim)).max())
    if longest / spec.dt > MAX_SAMPLES:
        raise ConfigError(
            f"flight.dt={spec.dt:g} is out of range: allowed >= {longest / MAX_SAMPLES:g} (s): at most "
            f"{MAX_SAMPLES:,} samples of the longest period ({longest:g} s)"
        )


def check_within_limits(curve: Curve, params: Tensor, spec: FlightSpec) -> None:
    """One design (1, D) outside the flight limits with ``flight.enforce=true``: a ConfigError naming its
    speed and load factor against the limits and, where the family knows it in closed form
    (:meth:`Curve.tau_within_limits`), the range of ``curve.tau`` that fits, rounded inwards so that a
    printed end pasted back flies within them."""
    params = curve.complete(params).reshape(-1, curve.dim)[:1]
    env = envelope_summary(flight_envelope(curve, params, spec), 0, spec)
    if env["within_limits"]:
        return

    def num(x: float | None) -> str:
        return "unbounded" if x is None else f"{x:.5g}"

    tau = float(curve.tau_of(params)[0])
    fits = curve.tau_within_limits(params, spec.v_min, spec.v_max, spec.load_max)
    if fits is None:
        hint = "allowed a design within them"
    else:
        lo, hi = math.ceil(fits[0] * 10.0 * (1 + 1e-9)) / 10.0, math.floor(fits[1] * 10.0 * (1 - 1e-9)) / 10.0
        hint = (
            f"allowed curve.tau in [{lo:g}, {hi:g}] (s) for this design"
            if lo <= hi
            else "no curve.tau flies this design within them"
        )
    raise ConfigError(
        f"curve.tau={tau:g}: the design flies outside the flight limits, which flight.enforce=true makes "
        f"binding: speed {num(env['speed_min_mps'])}-{num(env['speed_max_mps'])} m/s (allowed "
        f"{spec.v_min:g}-{spec.v_max:g} m/s), load factor up to {num(env['load_factor_max'])} (allowed <= "
        f"{spec.load_max:g}): {hint}, or flight.enforce=false to report it"
    )


KEYS = ("speed_min_mps", "speed_max_mps", "load_factor_max", "radius_max_m", "time_outside_s", "period_s")
"""Per-design numbers of :func:`flight_envelope`, each (B,) float64."""


def flight_envelope(curve: Curve, params: Tensor, spec: FlightSpec = FlightSpec()) -> dict[str, Tensor]:
    """The flight envelope of each design (B, D) over one period of its motion, all UAVs together:

    ``speed_min_mps`` / ``speed_max_mps`` (m/s), ``load_factor_max`` (n, 1), ``radius_max_m``
    (largest distance from the cell's centre, m), ``time_outside_s`` (the most time any one UAV
    spends outside the limits in one period, s: samples x ``flight.dt``), ``period_s``, and
    ``within`` (bool: no sample outside). A sample whose state is not finite (a spiral's centre
    hit exactly) counts as outside, with an infinite speed and load factor.

    The numbers are those of every sample read (:func:`sampled_envelope`, the reference); where the
    family names the corners of its motion (:meth:`Curve.flight_corners`) only the samples that can
    decide them are read (:func:`searched_envelope`). On the hot path's thread policy
    (:mod:`uavrl.physics.threads`: its ops are small, one torch thread)."""
    params = curve.complete(params).reshape(-1, curve.dim)
    with torch_threads(torch_threads_for(CHUNK_SAMPLES, torch.get_num_threads())):
        corners = curve.flight_corners(params)
        if corners is None:
            return sampled_envelope(curve, params, spec)
        return searched_envelope(curve, params, corners, spec)


def _step_counts(curve: Curve, params: Tensor, spec: FlightSpec) -> tuple[Tensor, list[int]]:
    """Periods (B,) s and sample counts ``ceil(period / flight.dt)`` (at least 1), refused beyond
    :data:`MAX_SAMPLES` (the entry points refuse it first, :func:`check_flight_dt`)."""
    periods = curve.period(params).to(torch.float64)
    counts = [max(1, math.ceil(p / spec.dt - 1e-9)) for p in periods.tolist()]
    if counts and max(counts) > MAX_SAMPLES:
        check_flight_dt(curve, spec, params)
    return periods, counts


def sampled_envelope(curve: Curve, params: Tensor, spec: FlightSpec = FlightSpec()) -> dict[str, Tensor]:
    """:func:`flight_envelope` from every sample of every UAV: the reference, and the envelope of a
    family whose corners are unknown. Memory stays bounded (passes of :data:`CHUNK_SAMPLES`)."""
    params = curve.complete(params).reshape(-1, curve.dim)
    periods, counts = _step_counts(curve, params, spec)
    B, N = params.shape[0], curve.scenario.N
    acc = _no_extremes(B)
    time_out = torch.zeros(B, N, dtype=torch.float64)
    groups: dict[int, list[int]] = {}
    for i, n in enumerate(counts):
        groups.setdefault(n, []).append(i)
    if N * sum(n * len(rows) for n, rows in groups.items()) > CHUNK_SAMPLES:
        stop.phase("flight")
    for n, rows in groups.items():
        # designs and time in chunks of at most CHUNK_SAMPLES UAV-samples (memory stays bounded)
        per = max(1, CHUNK_SAMPLES // (N * n))
        for r0 in range(0, len(rows), per):
            idx = torch.tensor(rows[r0 : r0 + per], dtype=torch.long)
            span = periods.index_select(0, idx)
            steps = max(1, CHUNK_SAMPLES // (N * len(idx)))
            for j0 in range(0, n, steps):
                stop.check()  # between passes: a long period stops within one
                j1 = min(n, j0 + steps)
                part = _chunk(curve, params.index_select(0, idx), span, j0, j1, n, spec)
                for k in acc:
                    pick = torch.minimum if k == "speed_min_mps" else torch.maximum
                    acc[k][idx] = pick(acc[k][idx], part[k])
                time_out[idx] += part["time_out"]
    return _result(acc, time_out, periods)


def _no_extremes(B: int) -> dict[str, Tensor]:
    return {
        "speed_min_mps": torch.full((B,), math.inf, dtype=torch.float64),
        "speed_max_mps": torch.full((B,), -math.inf, dtype=torch.float64),
        "load_factor_max": torch.full((B,), -math.inf, dtype=torch.float64),
        "radius_max_m": torch.full((B,), -math.inf, dtype=torch.float64),
    }


def _result(acc: dict[str, Tensor], time_out: Tensor, periods: Tensor) -> dict[str, Tensor]:
    out = {**acc, "time_outside_s": time_out.amax(-1), "period_s": periods.clone()}
    out["within"] = time_out.amax(-1) == 0
    return out


CHUNK_SAMPLES = 1 << 18
"""UAV-samples (designs x UAVs x times) per pass of :func:`sampled_envelope`: about 70 MB of
temporaries at most, whatever the period and ``flight.dt``."""


def _chunk(curve: Curve, params: Tensor, span: Tensor, j0: int, j1: int, n: int, spec: FlightSpec) -> dict[str, Tensor]:
    """The envelope of samples j0 .. j1 - 1 of n (designs ``params`` (b, D), periods ``span`` (b,)):
    per design the extremes, and per design and UAV the time outside (b, N). Sample j1 (the next
    period's first when j1 = n) is evaluated too, for the turn out of j1 - 1."""
    j = torch.arange(j0, j1 + 1, dtype=torch.float64)
    t = (j + 0.5) * spec.dt  # the last one, at (n + 1/2) dt when j1 = n, is replaced per design below
    kin = curve.kinematics(params, t, derivatives=True)  # (b, N, L + 1, 2)
    _require_derivatives(curve, kin)
    if j1 == n:  # the next period's first sample, at period + dt/2: its state, by periodicity
        first = curve.kinematics(params, torch.tensor([0.5 * spec.dt], dtype=torch.float64), derivatives=True)
        for x, y in ((kin.pos, first.pos), (kin.vel, first.vel), (kin.acc, first.acc)):
            x[:, :, -1:] = y
    # each sample stands for dt, the last of a period that is no whole number of steps for what is left
    share = torch.full((params.shape[0], 1, j1 - j0), spec.dt, dtype=torch.float64)
    if j1 == n:
        share[:, 0, -1] = span - (n - 1) * spec.dt
    vel = kin.vel
    speed_all = torch.hypot(vel[..., 0], vel[..., 1])
    turn = turn_rate_accel(vel, speed_all, share)  # (b, N, L)
    got = _limits(curve, vel[:, :, :-1], kin.acc[:, :, :-1], kin.pos[:, :, :-1], speed_all[..., :-1], turn, spec)
    speed, load, radius = got["speed"], got["load"], got["radius"]
    return {
        "speed_min_mps": speed.flatten(1).amin(-1),
        "speed_max_mps": speed.flatten(1).amax(-1),
        "load_factor_max": load.flatten(1).amax(-1),
        "radius_max_m": radius.flatten(1).amax(-1),
        "time_out": (got["outside"].to(torch.float64) * share).sum(-1),
    }


def _require_derivatives(curve: Curve, kin: Kinematics) -> None:
    if kin.vel is None or kin.acc is None:
        raise FlightUnavailable(
            f"curve={curve.name} gives no velocities and accelerations (local_polar with "
            "derivatives), so its flight envelope cannot be read"
        )


def _limits(
    curve: Curve,
    vel: Tensor,
    acc: Tensor,
    pos: Tensor,
    speed: Tensor,
    turn: Tensor,
    spec: FlightSpec,
    parts: bool = False,
) -> dict[str, Tensor]:
    """Per sample: speed (m/s), load factor, radius (m) (each infinite where the state is not finite),
    whether the state is not finite (``bad``) and whether the sample is outside the limits; with
    ``parts`` also the load factors of the exact normal acceleration and of the turn alone, whose
    larger is ``load`` (sqrt(1 + (a/g)^2) is monotone in rounding too)."""
    s = curve.scenario
    exact = (vel[..., 0] * acc[..., 1] - vel[..., 1] * acc[..., 0]).abs() / speed
    normal = torch.maximum(exact, turn)
    load = torch.sqrt(1.0 + (normal / s.g) ** 2)
    radius = torch.hypot(pos[..., 0], pos[..., 1])
    bad = ~(torch.isfinite(speed) & torch.isfinite(load) & torch.isfinite(radius))
    speed = torch.where(bad, math.inf, speed)
    load = torch.where(bad, math.inf, load)
    radius = torch.where(bad, math.inf, radius)
    outside = (
        bad | (speed < spec.v_min) | (speed > spec.v_max) | (load > spec.load_max) | (radius > s.rho * (1.0 + RIM_RTOL))
    )
    out = {"speed": speed, "load": load, "radius": radius, "bad": bad, "outside": outside}
    if parts:
        out["load_exact"] = torch.where(bad, math.inf, torch.sqrt(1.0 + (exact / s.g) ** 2))
        out["load_turn"] = torch.where(bad, math.inf, torch.sqrt(1.0 + (turn / s.g) ** 2))
    return out


# ---- the searched envelope: the samples that decide it, on the families' closed forms ---------------
WINDOW = 3
"""Samples either side of a corner (and at either end of the period) read one by one: a corner's
place in sample time is known to rounding, so the two samples around it are read and three more
each side: a stretch between corners ends and is flanked by samples whose turn to the next stays
in the stretch's piece."""

SUB_KNOTS = 4
"""Knots into which a stretch that may hold an extremum or a limit crossing is split again."""

FLAT_RTOL = 1e-12
"""A quantity that varies by no more than this (relative) over a stretch's knots is flat there: no
extremum is searched (a ring's speed is the same at every sample to rounding, 1e-16)."""


def searched_envelope(
    curve: Curve, params: Tensor, corners: Tensor, spec: FlightSpec = FlightSpec()
) -> dict[str, Tensor]:
    """:func:`sampled_envelope`'s numbers from the samples that decide them.

    Each UAV's samples j = 0 .. n-1 (at (j + 1/2) ``flight.dt``) are split at its corners (the
    family's :meth:`Curve.flight_corners` shifted by its start offset): the samples within
    :data:`WINDOW` of a corner or an end of the period are read one by one; between them the motion
    is smooth and each of speed, load factor (of the exact normal acceleration and of the turn to
    the next sample) and radius has at most one extremum between neighbouring knots
    (:attr:`Curve.flight_knots` per stretch; a spiral's speed has at most one minimum on a leg,
    speed^2 = (rho/tau)^2 (1/(4u) + (zeta alpha)^2 u^(2 alpha - 1)), alpha = 1/(2k); on an oval's
    quarter every quantity is monotone in the radius). A stretch is read at its knots; the cell next
    to a knot that is a local extremum on the side where the knot's neighbouring sample is higher,
    and the cells whose two knots differ in a limit they break, are split again
    (:data:`SUB_KNOTS`), down to single samples; every other cell's samples break exactly the
    limits its knots break and lie between their values, so they count as dt each without being read.
    Every sample read is read as the reference reads it (:meth:`Curve.uav_kinematics`, the same
    arithmetic), so the extremes are the reference's samples and the time outside counts the same
    samples."""
    B, N = params.shape[0], curve.scenario.N
    periods, counts = _step_counts(curve, params, spec)
    n = torch.tensor(counts, dtype=torch.long)
    start, _ = curve.uav_schedule(params)  # (B, N) s
    acc = _no_extremes(B)
    time_out = torch.zeros(B * N, dtype=torch.float64)
    ctx = _Search(curve, params, periods, n, spec, acc, time_out)
    # the corners of every UAV in sample time, over the copies of the period its samples span
    period = periods[:, None, None, None]
    copies = int(math.ceil(max(counts) * spec.dt / float(periods.min()))) + 3
    shift = torch.floor(-start / periods[:, None])[:, :, None, None] - 1.0  # (B, N, 1, 1)
    m = shift + torch.arange(copies, dtype=torch.float64)[None, None, None, :]
    at = (corners[:, None, :, None] + start[:, :, None, None] + m * period) / spec.dt - 0.5
    near = torch.arange(-WINDOW, WINDOW + 2, dtype=torch.float64)
    idx = (torch.floor(at)[..., None] + near).reshape(B, N, -1)
    last = (n - 1)[:, None, None].to(torch.float64)
    ends = torch.cat(
        (
            torch.arange(WINDOW + 1, dtype=torch.float64).expand(B, N, -1),
            (last - torch.arange(WINDOW + 1, dtype=torch.float64)).expand(B, N, -1),
        ),
        -1,
    )
    idx = torch.cat((idx, ends), -1)
    idx = torch.minimum(idx.clamp(min=0.0), last).to(torch.long)
    idx, _ = torch.sort(idx, -1)
    fresh = torch.ones_like(idx, dtype=torch.bool)
    fresh[..., 1:] = idx[..., 1:] != idx[..., :-1]
    bi = torch.arange(B * N).reshape(B, N, 1).expand_as(idx)
    got = ctx.read(bi[fresh], idx[fresh], torch.ones(int(fresh.sum()), dtype=torch.bool))
    # each read sample's record, at every place of idx (a repeat reads as its first)
    first_of = (torch.cumsum(fresh.reshape(-1), 0) - 1).reshape(idx.shape)
    rec = _record(got)
    # the stretches between them: (UAV row, first, last sample: both read), with the records of
    # those two and the shape numbers of the samples just outside them (read too, or unknown)
    keep = idx[..., 1:] - idx[..., :-1] >= 2
    lo, hi = idx[..., :-1][keep], idx[..., 1:][keep]
    rows = bi[..., 1:][keep]

    # every UAV row's sorted samples as one sorted list of keys row * stride + j (stride > the last
    # sample + 2: a neighbour -1 or n of a row never reads as another row's sample)
    stride = int(n.max()) + 2
    keys = (bi * stride + idx).reshape(-1)
    first_flat = first_of.reshape(-1)

    def beside(j: Tensor) -> Tensor:
        """Shape numbers of the samples ``j`` of the stretches' rows where read, else -inf (G, SHAPE)."""
        q = rows * stride + j
        pos = torch.searchsorted(keys, q).clamp(max=keys.numel() - 1)
        return torch.where((keys[pos] == q)[:, None], rec[first_flat[pos], :SHAPE], -math.inf)

    out_lo = beside(lo - 1)
    out_hi = beside(hi + 1)
    segs = (rows, lo, hi, rec[first_of[..., :-1][keep]], rec[first_of[..., 1:][keep]], out_lo, out_hi)
    knots = int(curve.flight_knots)
    while segs[0].numel():
        stop.check()
        segs = ctx.search(*segs, knots)
        knots = SUB_KNOTS
    return _result(acc, time_out.reshape(B, N), periods)


class _Search:
    """The state of one :func:`searched_envelope`: reads samples, keeps the extremes and the time outside."""

    def __init__(
        self,
        curve: Curve,
        params: Tensor,
        periods: Tensor,
        n: Tensor,
        spec: FlightSpec,
        acc: dict[str, Tensor],
        time_out: Tensor,
    ) -> None:
        self.curve, self.params, self.periods, self.n, self.spec = curve, params, periods, n, spec
        self.N = curve.scenario.N
        self.acc, self.time_out = acc, time_out
        start, phase = curve.uav_schedule(params)  # (B, N) each: per UAV row below
        self.start, self.phase = start.reshape(-1), phase.reshape(-1)

    def evaluate(self, row: Tensor, j: Tensor) -> dict[str, Tensor]:
        """Samples ``j`` (S,) of the UAVs ``row`` (S,) (design * N + UAV), as the reference reads them."""
        b, uav = row // self.N, row % self.N
        dt = self.spec.dt
        n = self.n.index_select(0, b)
        last = j == n - 1
        t = (j.to(torch.float64) + 0.5) * dt
        t_next = torch.where(last, 0.5 * dt, ((j + 1).to(torch.float64) + 0.5) * dt)
        rows = self.params.index_select(0, b)
        start, phase = self.start.index_select(0, row), self.phase.index_select(0, row)
        kin = self.curve.uav_kinematics(
            torch.cat((rows, rows)),
            torch.cat((uav, uav)),
            torch.cat((t, t_next)),
            (torch.cat((start, start)), torch.cat((phase, phase))),
        )
        _require_derivatives(self.curve, kin)
        assert kin.vel is not None and kin.acc is not None
        S = j.shape[0]
        share = torch.where(
            last, self.periods.index_select(0, b) - (n - 1).to(torch.float64) * dt, torch.full_like(t, dt)
        )
        pair = torch.stack((kin.vel[:S], kin.vel[S:]), -2)  # (S, 2, 2): this sample's velocity, the next's
        speed_pair = torch.hypot(pair[..., 0], pair[..., 1])
        turn = turn_rate_accel(pair, speed_pair, share[:, None])[:, 0]
        got = _limits(self.curve, kin.vel[:S], kin.acc[:S], kin.pos[:S], speed_pair[:, 0], turn, self.spec, parts=True)
        got["share"] = share
        return got

    def absorb(self, row: Tensor, got: dict[str, Tensor], counted: Tensor) -> None:
        """Fold samples into the extremes (all of them) and the time outside (those ``counted``)."""
        b = row // self.N
        for key, q, how in (
            ("speed_min_mps", "speed", "amin"),
            ("speed_max_mps", "speed", "amax"),
            ("load_factor_max", "load", "amax"),
            ("radius_max_m", "radius", "amax"),
        ):
            self.acc[key].scatter_reduce_(0, b, got[q], how)
        spent = torch.where(counted & got["outside"], got["share"], 0.0)
        self.time_out.index_add_(0, row, spent)

    def read(self, row: Tensor, j: Tensor, counted: Tensor) -> dict[str, Tensor]:
        got = self.evaluate(row, j)
        self.absorb(row, got, counted)
        return got

    def search(
        self,
        row: Tensor,
        lo: Tensor,
        hi: Tensor,
        rec_lo: Tensor,
        rec_hi: Tensor,
        out_lo: Tensor,
        out_hi: Tensor,
        knots: int,
    ) -> tuple[Tensor, ...]:
        """Stretches ``lo .. hi`` of UAV rows ``row`` (G,), both ends read (their records
        :func:`_record` ``rec_lo``, ``rec_hi``), beside samples whose shape numbers are ``out_lo``,
        ``out_hi`` (G, Q): a stretch of at most ``knots`` steps is read whole; a longer one at
        ``knots - 1`` inner knots, and its cells that may hold more are returned, the next round's
        stretches."""
        r = torch.arange(1, knots)
        span = hi - lo
        small = span <= knots
        j = torch.where(small[:, None], lo[:, None] + r, lo[:, None] + (r * span[:, None]) // knots)  # (G, K - 1)
        real = ~small[:, None] | (r < span[:, None])
        rows = row[:, None].expand_as(j)
        got = self.read(rows[real], j[real], torch.ones(int(real.sum()), dtype=torch.bool))
        big = ~small
        if not bool(big.any()):
            return tuple(x[:0] for x in (row, lo, hi, rec_lo, rec_hi, out_lo, out_hi))
        # the knots of the long stretches, (G', K + 1) each, between the samples outside them
        at = torch.zeros(real.shape, dtype=torch.long)
        at[real] = torch.arange(int(real.sum()))
        inner_rec = _record(got)[at[big]]
        rec = torch.cat((rec_lo[big][:, None], inner_rec, rec_hi[big][:, None]), 1)  # (G', K + 1, R)
        line = torch.cat((out_lo[big][:, None], rec[..., :SHAPE], out_hi[big][:, None]), 1)  # (G', K + 3, Q)
        kj = torch.cat((lo[big][:, None], j[big], hi[big][:, None]), 1)
        cells, peak = _cells_to_split(rec, line, self.spec, self.curve.scenario)  # (G', K), (G', K + 1, Q)
        cells |= self._peak_sides(row[big], kj, rec[..., :SHAPE], peak)
        inner = kj[:, 1:] - kj[:, :-1] - 1  # samples inside each cell
        settled = ~cells & (inner > 0)
        # a settled cell's samples break what its knots break: dt each where outside
        outside = rec[:, :-1, SHAPE + 1] > 0
        spent = (inner * settled * outside).sum(-1).to(torch.float64) * self.spec.dt
        self.time_out.index_add_(0, row[big], spent)
        split = cells & (inner > 0)
        rows2 = row[big][:, None].expand_as(split)
        return (
            rows2[split],
            kj[:, :-1][split],
            kj[:, 1:][split],
            rec[:, :-1][split],
            rec[:, 1:][split],
            line[:, :-3][split],
            line[:, 3:][split],
        )

    def _peak_sides(self, row: Tensor, kj: Tensor, shape: Tensor, peak: Tensor) -> Tensor:
        """(G, K) bool: for each knot ``kj`` (G, K + 1) that is a local maximum of a shape number
        (``peak``), the cell on the side where the sample next to it is higher (none where neither
        is: the knot is the stretch's maximum of that number, at most one extremum lying between
        neighbouring knots). The samples next to it are read, not counted (their cells count them)."""
        G, K1 = kj.shape
        split = torch.zeros(G, K1 - 1, dtype=torch.bool)
        at = peak.any(-1)  # (G, K + 1)
        some = at.any(-1)
        if not bool(some.any()):
            return split
        # only the stretches with a peak (the others split nothing here)
        g = torch.nonzero(some).squeeze(-1)
        row, kj, shape, peak, at = row[g], kj[g], shape[g], peak[g], at[g]
        r = torch.arange(K1)
        both = torch.stack((at & (r > 0), at & (r < K1 - 1)), -1)  # (G, K + 1, 2): the neighbours inside
        rows = row[:, None, None].expand_as(both)
        js = kj[..., None] + torch.tensor([-1, 1])
        got = self.read(rows[both], js[both], torch.zeros(int(both.sum()), dtype=torch.bool))
        nb = torch.full((*both.shape, SHAPE), -math.inf, dtype=torch.float64)
        nb[both] = _shape(got)
        higher = (nb > shape[:, :, None, :]) & peak[:, :, None, :]  # (G, K + 1, 2, Q)
        higher = higher.any(-1)
        split[g] = higher[:, 1:, 0] | higher[:, :-1, 1]  # knot r + 1's left or knot r's right neighbour higher: cell r
        return split


SHAPE = 5
"""Columns of :func:`_shape`: speed, -speed, the load factors of the exact normal acceleration and
of the turn, radius (each to be maximised)."""


def _shape(got: dict[str, Tensor]) -> Tensor:
    """(..., SHAPE): the numbers whose extremes are searched, each to be maximised."""
    return torch.stack((got["speed"], -got["speed"], got["load_exact"], got["load_turn"], got["radius"]), -1)


def _record(got: dict[str, Tensor]) -> Tensor:
    """(S, SHAPE + 2): a read sample's shape numbers, then 1.0 where its state is not finite, and
    1.0 where it is outside the limits (what the search keeps of the ends of a stretch)."""
    flags = torch.stack((got["bad"], got["outside"]), -1).to(torch.float64)
    return torch.cat((_shape(got), flags), -1)


def _cells_to_split(rec: Tensor, line: Tensor, spec: FlightSpec, s: Scenario) -> tuple[Tensor, Tensor]:
    """The cells between knots (records ``rec`` (G, K + 1, R), :func:`_record`) that must be read
    further for the time outside, (G, K) bool: those whose two knots differ in a limit they break,
    unless both break another (every sample between them is then outside), and those with a state
    that is not finite; and (G, K + 1, Q) bool, the knots that are a local maximum of a shape number
    not flat over the stretch (``line`` (G, K + 3, Q): the knots' numbers between those of the
    samples just outside), next to which the stretch's maximum of that number may lie."""
    speed, load_exact, load_turn, radius = rec[..., 0], rec[..., 2], rec[..., 3], rec[..., 4]
    bad = rec[..., SHAPE] > 0
    breaks = torch.stack(
        (
            speed < spec.v_min,
            speed > spec.v_max,
            load_exact > spec.load_max,
            load_turn > spec.load_max,
            radius > s.rho * (1.0 + RIM_RTOL),
            bad,
        ),
        -1,
    )
    # a limit crossed inside a cell matters unless another is broken all through it (both knots)
    held = (breaks[:, 1:] & breaks[:, :-1]).any(-1)
    split = ((breaks[:, 1:] != breaks[:, :-1]).any(-1) & ~held) | bad[:, 1:] | bad[:, :-1]
    v = line[:, 1:-1]  # the knots
    top, low = v.amax(1, keepdim=True), v.amin(1, keepdim=True)
    flat = (top - low) <= FLAT_RTOL * torch.maximum(top.abs(), low.abs())  # (G, 1, Q)
    # above the sample before, not below the one after (a NaN neighbour: as if lower)
    peak = ~(line[:, :-2] >= v) & ~(line[:, 2:] > v) & ~flat
    return split, peak


def turn_rate_accel(vel: Tensor, speed: Tensor, step: Tensor) -> Tensor:
    """Normal acceleration (m/s^2) implied by the turn from each sample's velocity (..., L + 1, 2)
    to the next's, (..., L): mean speed x heading change / ``step`` (s).

    Smooth paths read about their exact normal acceleration (a circle: v^2/r exactly); a corner
    the family flies in zero time (the oval's quarter joins, the spiral's U-turn at the rim) has no
    finite acceleration of its own, and reads as a turn of its full angle within one step, so the
    envelope sees it (its value grows like 1/dt: such a corner is outside any load limit)."""
    a, b = vel[..., :-1, :], vel[..., 1:, :]
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = (a * b).sum(-1)
    turn = torch.atan2(cross.abs(), dot)  # heading change in [0, pi] rad
    return 0.5 * (speed[..., :-1] + speed[..., 1:]) * turn / step


def envelope_rows(env: dict[str, Tensor], start: int, stop_: int) -> dict[str, Tensor]:
    """Designs ``start`` .. ``stop_`` - 1 of an envelope (or its ``unavailable`` reason as it is)."""
    if "unavailable" in env:
        return env
    return {k: v[start:stop_] for k, v in env.items()}


def envelope_summary(env: dict[str, Tensor], i: int, spec: FlightSpec) -> dict[str, Any]:
    """Design ``i`` of :func:`flight_envelope` as JSON-ready numbers, with the limits beside them
    (an unbounded speed or load factor, a state the physics cannot place, is ``None``)."""

    def num(x: Tensor) -> float | None:
        v = float(x)
        return v if math.isfinite(v) else None

    return {
        **{k: num(env[k][i]) for k in KEYS},
        "within_limits": bool(env["within"][i]),
        "limits": {
            "v_min_mps": spec.v_min,
            "v_max_mps": spec.v_max,
            "load_max": spec.load_max,
            "dt_s": spec.dt,
            "enforced": bool(spec.enforce),
        },
    }
