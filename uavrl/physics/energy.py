"""Fixed-wing propulsion power: eq. (8) from exact derivatives, closed forms (13) and (16).

All powers are in W, speeds in m/s, accelerations in m/s^2, times in s.

Average-power methods (``energy.method``), each sampled every ``energy.dt`` seconds:

* spiral ``leg``: mean of eq. (8) (= eq. 13) over one outbound leg at t = dt, 2 dt, ..., tau,
  including the m A.V term, as the paper appears to do. That term is d/dt of the kinetic energy
  m|V|^2/2, which is infinite at the centre (radial speed rho/(2 sqrt(t tau))), so the leg mean
  tends to -infinity like -1/dt as dt -> 0.
* spiral ``cycle``: the same samples without m A.V, which integrates to zero over the closed 4 tau
  cycle. Still grows like 1/sqrt(dt) through c1|V|^3 near the centre: the spiral family itself
  needs unbounded speed there, so dt acts as a stated regulariser.
* oval ``eq16``: eq. (16) (the ring power at radius q) averaged over q in [a, b] (midpoint rule).
* oval ``exact``: eq. (8) on the true curve over one period (midpoint rule), smooth parts only:
  the turns at the quarter joins are instantaneous and carry no sampled power.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from uavrl.errors import check_choice, check_range
from uavrl.physics.scenario import Scenario
from uavrl.physics.trajectories import Curve, Kinematics, Oval, Spiral

METHODS: dict[str, tuple[str, ...]] = {"spiral": ("cycle", "leg"), "oval": ("exact", "eq16")}
"""Allowed ``energy.method`` per curve; the first is the default (``energy.method=default``)."""


def resolve_method(curve_name: str, method: str) -> str:
    """Map ``default`` to the curve's physically meaningful method and check the choice."""
    allowed = METHODS[curve_name]
    if method == "default":
        return allowed[0]
    return check_choice(f"energy.method (curve={curve_name})", method, ("default", *allowed))


def power_eq8(kin: Kinematics, scenario: Scenario, kinetic: bool = True) -> Tensor:
    """Instantaneous power of eq. (8) in W from velocity and acceleration (last dim x, y).

    P = c1 |V|^3 + c2/|V| (1 + (|A|^2 - (A.V)^2/|V|^2)/g^2) + m A.V ; ``kinetic=False`` drops m A.V.
    """
    v2 = (kin.vel**2).sum(-1)
    a2 = (kin.acc**2).sum(-1)
    av = (kin.acc * kin.vel).sum(-1)
    v = torch.sqrt(v2)
    s = scenario
    # a UAV at rest (a degenerate oval a = b = 0) needs infinite induced power, not NaN
    bend = torch.where(v2 > 0, a2 - av**2 / v2, torch.zeros_like(v2))
    p = s.c1 * v**3 + s.c2 / v * (1.0 + bend / s.g**2)
    return p + s.m * av if kinetic else p


def spiral_power_eq13(t: Tensor, k: Tensor, zeta: Tensor, scenario: Scenario, kinetic: bool = True) -> Tensor:
    """Closed form (13): power in W at time ``t`` (s, from the leg's start, 0 < t <= tau) on the spiral."""
    s = scenario
    tau, rho = s.tau, s.rho
    w = zeta**2 * (t / tau) ** (1.0 / k)
    x = rho**2 * (k**2 + w) / (k**2 * t * tau)  # = 4 |V|^2
    bend = rho**2 * w * (k + k**2 + w) ** 2 / (16.0 * k**4 * t**3 * s.g**2 * tau * (k**2 + w))
    p = 0.125 * s.c1 * x**1.5 + 2.0 * s.c2 * (1.0 + bend) / torch.sqrt(x)
    if kinetic:
        p = p + s.m * rho**2 * (-(k**3) - (k - 1.0) * w) / (8.0 * k**3 * t**2 * tau)
    return p


def oval_power_eq16(q: Tensor, scenario: Scenario) -> Tensor:
    """Closed form (16): power in W of a ring of radius ``q`` (m) flown once per tau."""
    s = scenario
    return s.tau / (2.0 * math.pi * q) * (
        s.c2 + 16.0 * math.pi**4 * q**2 * (s.c2 + s.c1 * s.g**2 * q**2) / (s.g**2 * s.tau**4)
    )


def _samples(length: float, dt: float, midpoint: bool, dtype: torch.dtype, device: torch.device) -> Tensor:
    n = max(1, int(math.floor(length / dt + 1e-9)))
    j = torch.arange(n, dtype=dtype, device=device)
    return (j + 0.5) * dt if midpoint else (j + 1.0) * dt


def average_power(curve: Curve, params: Tensor, method: str = "default", dt: float = 1.0) -> Tensor:
    """Average propulsion power in W of one UAV for each design row of ``params`` (B, 2).

    All UAVs fly the same path shifted in time and rotated, so one UAV's average is everyone's.
    """
    dt = check_range("energy.dt", dt, low=0.0, low_open=True)
    method = resolve_method(curve.name, method)
    params = torch.as_tensor(params, dtype=torch.float64)
    device = params.device
    tau = curve.scenario.tau
    p = params[:, None, :]
    if isinstance(curve, Spiral):
        t = _samples(tau, dt, midpoint=False, dtype=params.dtype, device=device)[None, :]
        kin = curve.leg_polar(p, t / tau, 1.0 / tau, derivatives=True).to_cartesian()
        return power_eq8(kin, curve.scenario, kinetic=(method == "leg")).mean(-1)
    if isinstance(curve, Oval):
        if method == "eq16":
            t = _samples(tau / 4.0, dt, midpoint=True, dtype=params.dtype, device=device)[None, :]
            q = p[..., 0] + (p[..., 1] - p[..., 0]) * t / (tau / 4.0)
            return oval_power_eq16(q, curve.scenario).mean(-1)
        t = _samples(tau, dt, midpoint=True, dtype=params.dtype, device=device)[None, :]
        kin = curve.local_polar(p, t, derivatives=True).to_cartesian()
        return power_eq8(kin, curve.scenario).mean(-1)
    raise TypeError(f"no energy model for curve {type(curve).__name__}")
