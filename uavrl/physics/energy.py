"""Fixed-wing propulsion power: eq. (8) from exact derivatives, closed forms (13) and (16).

All powers are in W, speeds in m/s, accelerations in m/s^2, times in s. The average-power methods
(``energy.method``) belong to the trajectory families (:mod:`uavrl.physics.curves`): each family
declares the methods it offers and samples them every ``energy.dt`` seconds.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavrl.core.lazy import lazy_import
from uavrl.physics.scenario import Scenario

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

    from uavrl.physics.kinematics import Kinematics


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


def spiral_power_eq13(
    t: Tensor, k: Tensor, zeta: Tensor, tau: Tensor | float, scenario: Scenario, kinetic: bool = True
) -> Tensor:
    """Closed form (13): power in W at time ``t`` (s, from the leg's start, 0 < t <= tau) on the
    spiral whose leg takes ``tau`` s (broadcast against ``t``, ``k``, ``zeta``)."""
    s = scenario
    rho = s.rho
    w = zeta**2 * (t / tau) ** (1.0 / k)
    x = rho**2 * (k**2 + w) / (k**2 * t * tau)  # = 4 |V|^2
    bend = rho**2 * w * (k + k**2 + w) ** 2 / (16.0 * k**4 * t**3 * s.g**2 * tau * (k**2 + w))
    p = 0.125 * s.c1 * x**1.5 + 2.0 * s.c2 * (1.0 + bend) / torch.sqrt(x)
    if kinetic:
        p = p + s.m * rho**2 * (-(k**3) - (k - 1.0) * w) / (8.0 * k**3 * t**2 * tau)
    return p


def oval_power_eq16(q: Tensor, tau: Tensor | float, scenario: Scenario) -> Tensor:
    """Closed form (16): power in W of a ring of radius ``q`` (m) flown once per ``tau`` s
    (broadcast against ``q``)."""
    s = scenario
    return (
        tau
        / (2.0 * math.pi * q)
        * (s.c2 + 16.0 * math.pi**4 * q**2 * (s.c2 + s.c1 * s.g**2 * q**2) / (s.g**2 * tau**4))
    )
