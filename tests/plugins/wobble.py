"""A third trajectory family for the extension tests: a three-lobed ring with a speed surge.

Design (radius, depth, surge, tau): each UAV flies once round the cell per tau (the flight period
the base class gives every family, read per design with ``tau_of``),

    r(t)   = radius (1 - depth (1 - cos(3 phi)) / 2),   phi = omega t,  omega = +-2 pi / tau,
    psi(t) = phi + surge sin(phi),

so the radius swings between radius (1 - depth) and radius three times a lap, and the angular speed
omega (1 + surge cos phi) between omega (1 - surge) and omega (1 + surge). With 0 < radius <= rho,
0 <= depth < 1 and 0 <= surge < 1 every design is a closed curve inside the cell (r <= radius <= rho)
that never reaches the centre (r >= radius (1 - depth) > 0) and never stops turning (psi' != 0), so
no cross-parameter rule is needed. depth = surge = 0 is the ring of radius ``radius``, flown exactly
as the oval family's ring a = b = radius. UAV i starts at T_i = i tau / N (no extra rotation).
The derivatives below are the exact time derivatives of r and psi; the base class turns them into
velocity and acceleration (and eq. 8's power, energy method ``exact``).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from uavrl.physics.curves import Curve, Param, Polar, register_curve

LOBES = 3
"""Radius swings per lap (an integer, so the path closes after one lap)."""


@register_curve
class Wobble(Curve):
    """Three-lobed ring with a sinusoidal angular-speed surge (see the module docstring)."""

    name = "wobble"
    params = (
        Param(
            "radius",
            3000.0,
            box=(500.0, 4000.0),
            unit="m",
            low=0.0,
            low_open=True,
            high="rho",
            doc="outer radius of the lobes",
        ),
        Param(
            "depth",
            0.3,
            box=(0.0, 0.9),
            low=0.0,
            high=1.0,
            high_open=True,
            doc="lobe depth: the radius dips to radius (1 - depth)",
        ),
        Param(
            "surge",
            0.3,
            box=(0.0, 0.9),
            low=0.0,
            high=1.0,
            high_open=True,
            doc="angular speed varies as omega (1 + surge cos(omega t))",
        ),
    )
    options = {"spin": ("ccw", "cw")}
    doc = "A test plugin (tests/plugins/wobble.py): three lobes per lap, non-uniform angular speed."

    def offsets(self, params: Tensor) -> tuple[Tensor, Tensor]:
        n = self.scenario.N
        i = torch.arange(1, n + 1, dtype=torch.float64, device=params.device)
        return i * self.tau_of(params)[:, None] / n, torch.zeros(n, dtype=torch.float64, device=params.device)

    def local_polar(self, params: Tensor, tl: Tensor, derivatives: bool = False) -> Polar:
        radius, depth, surge = params[..., 0], params[..., 1], params[..., 2]
        tau = self.tau_of(params)
        omega = (2.0 * math.pi / tau) * (1.0 if self.spin == "ccw" else -1.0)
        # every term is 2 pi-periodic in phi, so reducing t modulo tau changes nothing but rounding
        phi = omega * torch.remainder(tl, tau)
        half = 0.5 * radius * depth
        c3, s3 = torch.cos(LOBES * phi), torch.sin(LOBES * phi)
        r = radius - half + half * c3
        psi = phi + surge * torch.sin(phi)
        if not derivatives:
            return Polar(r, psi)
        m_om = LOBES * omega
        dr = -half * m_om * s3
        d2r = -half * m_om**2 * c3
        dpsi = omega * (1.0 + surge * torch.cos(phi))
        d2psi = -surge * omega**2 * torch.sin(phi)
        return Polar(r, psi, dr, dpsi, d2r, d2psi)
