"""Fixed-wing flight limits (``flight.*``): speed, load factor and position, per design.

A fixed-wing UAV cannot hover, cannot exceed its top speed and cannot turn arbitrarily tightly.
Over one period of each design's motion (``Curve.period``), sampled at the midpoints
t = (j + 1/2) dt of ``flight.dt`` steps, every UAV's state is read from the family's exact
derivatives (:meth:`~uavrl.physics.curves.base.Curve.kinematics`) and checked against:

* speed: ``flight.v_min`` <= |V| <= ``flight.v_max`` (m/s);
* load factor of a level turn: n = sqrt(1 + (a_n/g)^2) <= ``flight.load_max``, with the normal
  acceleration a_n = |V x A| / |V| (m/s^2) (the lift L = n W that keeps the turn level);
* position: inside the cell, |Q| <= ``scenario.rho`` (m).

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

from uavrl.lazy import lazy_import
import uavrl.stop as stop
from uavrl.errors import ConfigError
from uavrl.physics.curves.base import Curve
from uavrl.physics.scenario import RIM_RTOL, Scenario
from uavrl.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/lazy.py)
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
    load_max: float = setting(round(math.sqrt(1.0 + (ZENG_ZHANG_ACCEL_MAX / Scenario.g) ** 2), 4),
                              doc="largest load factor n = sqrt(1 + (a_n/g)^2) of a level turn (a_n <= 5 m/s^2)",
                              ge=1.0)
    dt: float = setting(0.1, doc="time between the samples of one period at which the limits are read", unit="s",
                        gt=0.0)
    enforce: bool | None = setting(None, optional=True,
                                   doc="true: a design outside the limits is infeasible in every problem; "
                                       "null: the family's default (off for the paper's, on for the free-form one)")

    def check(self) -> None:
        if not self.v_min < self.v_max:
            raise ConfigError(f"flight.v_min={self.v_min:g} is out of range: allowed < flight.v_max = "
                              f"{self.v_max:g} (m/s)")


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
        raise ConfigError(f"flight.enforce=true needs velocities and accelerations, and curve={curve.name} gives "
                          "positions only: allowed flight.enforce=false")


MAX_SAMPLES = 1_000_000
"""Samples of one period at most (``period / flight.dt``): about 2 s of work per design here."""


def check_flight_dt(curve: Curve, spec: FlightSpec, params: Tensor) -> None:
    """``flight.dt`` must leave at most :data:`MAX_SAMPLES` samples in the longest period of
    ``params`` (a ConfigError naming the key and the least step allowed)."""
    longest = float(curve.period(curve.complete(params).reshape(-1, curve.dim)).max())
    if longest / spec.dt > MAX_SAMPLES:
        raise ConfigError(f"flight.dt={spec.dt:g} is out of range: allowed >= {longest / MAX_SAMPLES:g} (s): at most "
                          f"{MAX_SAMPLES:,} samples of the longest period ({longest:g} s)")


KEYS = ("speed_min_mps", "speed_max_mps", "load_factor_max", "radius_max_m", "time_outside_s", "period_s")
"""Per-design numbers of :func:`flight_envelope`, each (B,) float64."""


def flight_envelope(curve: Curve, params: Tensor, spec: FlightSpec = FlightSpec()) -> dict[str, Tensor]:
    """The flight envelope of each design (B, D) over one period of its motion, all UAVs together:

    ``speed_min_mps`` / ``speed_max_mps`` (m/s), ``load_factor_max`` (n, 1), ``radius_max_m``
    (largest distance from the cell's centre, m), ``time_outside_s`` (the most time any one UAV
    spends outside the limits in one period, s: samples x ``flight.dt``), ``period_s``, and
    ``within`` (bool: no sample outside). A sample whose state is not finite (a spiral's centre
    hit exactly) counts as outside, with an infinite speed and load factor."""
    params = curve.complete(params).reshape(-1, curve.dim)
    periods = curve.period(params).to(torch.float64)
    B, N = params.shape[0], curve.scenario.N
    acc = {"speed_min_mps": torch.full((B,), math.inf, dtype=torch.float64),
           "speed_max_mps": torch.full((B,), -math.inf, dtype=torch.float64),
           "load_factor_max": torch.full((B,), -math.inf, dtype=torch.float64),
           "radius_max_m": torch.full((B,), -math.inf, dtype=torch.float64)}
    time_out = torch.zeros(B, N, dtype=torch.float64)
    groups: dict[int, list[int]] = {}
    for i, p in enumerate(periods.tolist()):
        groups.setdefault(max(1, math.ceil(p / spec.dt - 1e-9)), []).append(i)
    if groups and max(groups) > MAX_SAMPLES:  # the entry points refuse it first (check_flight_dt)
        check_flight_dt(curve, spec, params)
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
    out = {**acc, "time_outside_s": time_out.amax(-1), "period_s": periods.clone()}
    out["within"] = time_out.amax(-1) == 0
    return out


CHUNK_SAMPLES = 1 << 18
"""UAV-samples (designs x UAVs x times) per pass of :func:`flight_envelope`: about 70 MB of
temporaries at most, whatever the period and ``flight.dt``."""


def _chunk(curve: Curve, params: Tensor, span: Tensor, j0: int, j1: int, n: int, spec: FlightSpec) -> dict[str, Tensor]:
    """The envelope of samples j0 .. j1 - 1 of n (designs ``params`` (b, D), periods ``span`` (b,)):
    per design the extremes, and per design and UAV the time outside (b, N). Sample j1 (the next
    period's first when j1 = n) is evaluated too, for the turn out of j1 - 1."""
    s = curve.scenario
    j = torch.arange(j0, j1 + 1, dtype=torch.float64)
    t = (j + 0.5) * spec.dt  # the last one, at (n + 1/2) dt when j1 = n, is replaced per design below
    kin = curve.kinematics(params, t, derivatives=True)  # (b, N, L + 1, 2)
    if kin.vel is None or kin.acc is None:
        raise FlightUnavailable(f"curve={curve.name} gives no velocities and accelerations (local_polar with "
                                "derivatives), so its flight envelope cannot be read")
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
    vel, acc, pos, speed = vel[:, :, :-1], kin.acc[:, :, :-1], kin.pos[:, :, :-1], speed_all[..., :-1]
    normal = torch.maximum((vel[..., 0] * acc[..., 1] - vel[..., 1] * acc[..., 0]).abs() / speed, turn)
    load = torch.sqrt(1.0 + (normal / s.g) ** 2)
    radius = torch.hypot(pos[..., 0], pos[..., 1])
    bad_state = ~(torch.isfinite(speed) & torch.isfinite(load) & torch.isfinite(radius))
    speed = torch.where(bad_state, math.inf, speed)
    load = torch.where(bad_state, math.inf, load)
    radius = torch.where(bad_state, math.inf, radius)
    outside = (bad_state | (speed < spec.v_min) | (speed > spec.v_max) | (load > spec.load_max)
               | (radius > s.rho * (1.0 + RIM_RTOL)))
    return {"speed_min_mps": speed.flatten(1).amin(-1), "speed_max_mps": speed.flatten(1).amax(-1),
            "load_factor_max": load.flatten(1).amax(-1), "radius_max_m": radius.flatten(1).amax(-1),
            "time_out": (outside.to(torch.float64) * share).sum(-1)}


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


def envelope_summary(env: dict[str, Tensor], i: int, spec: FlightSpec) -> dict[str, Any]:
    """Design ``i`` of :func:`flight_envelope` as JSON-ready numbers, with the limits beside them
    (an unbounded speed or load factor, a state the physics cannot place, is ``None``)."""
    def num(x: Tensor) -> float | None:
        v = float(x)
        return v if math.isfinite(v) else None

    return {**{k: num(env[k][i]) for k in KEYS}, "within_limits": bool(env["within"][i]),
            "limits": {"v_min_mps": spec.v_min, "v_max_mps": spec.v_max, "load_max": spec.load_max,
                       "dt_s": spec.dt, "enforced": bool(spec.enforce)}}
