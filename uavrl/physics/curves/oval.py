"""Oval family, eq. (3)-(5): q = a + (b - a) s on each quarter of tau/4, reflected into the four quadrants.

Design (a, b, tau): a, b in m with 0 <= a <= b <= rho (b > 0: a UAV at rest would need infinite
power), tau > 0 the lap time in s (one closed lap, the period of the motion).

``traverse``:

* ``continuous``: quarters 2 and 4 run in reverse, so the closed curve is continuous: the angle is
  2 pi t/tau throughout and the radius a triangle wave between a and b.
* ``jump``: eq. (5) literally, with the same s in each quarter (the UAV jumps between quarters).

``schedule`` places the N copies:

* ``delay``: UAV i at Z(t - T_i), T_i = i tau/N (each design's own tau), on one common curve.
* ``rotate``: copies rotated by theta_i = 2 pi i/N, all starting together.
* ``both``: eq. (4) as written, delayed *and* rotated. With the continuous traverse the angle of Z is
  2 pi t/tau, so delay and rotation cancel: all N UAVs sit on one rotating ray (at different radii;
  for a ring a = b they coincide).

Energy methods:

* ``exact`` (default): eq. (8) on the true curve over one period (midpoint rule), smooth parts only:
  the turns at the quarter joins are instantaneous and carry no sampled power.
* ``eq16``: eq. (16) (the ring power at radius q) averaged over q in [a, b] (midpoint rule over one
  quarter of tau/4): it ignores the oval's radial speed (b - a) 4/tau.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavrl.core.errors import ConfigError
from uavrl.core.lazy import lazy_import
from uavrl.physics.curves.base import (
    Curve,
    Param,
    Polar,
    Where,
    design_prefix,
    first_row,
    sampled_mean,
    sign_of,
)
from uavrl.physics.curves.registry import register_curve
from uavrl.physics.energy import oval_power_eq16

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor


@register_curve
class Oval(Curve):
    """Eq. (3)-(5), with the ``traverse`` and ``schedule`` conventions of the module docstring."""

    name = "oval"
    params = (
        Param("a", 2510.0, box=(0.0, 4000.0), unit="m", low=0.0, doc="radius at the start of each quarter"),
        Param(
            "b",
            4000.0,
            box=(50.0, 4000.0),
            unit="m",
            low=0.0,
            low_open=True,
            high="rho",
            doc="radius at the end of each quarter (a <= b)",
        ),
    )
    options = {"schedule": ("delay", "rotate", "both"), "traverse": ("continuous", "jump")}
    energy_methods = ("exact", "eq16")
    smooth_pieces = 4  # the quarters of eq. (5)
    doc = "Table 3's 'Oval 2' is the default design (a = 2510 m, b = 4000 m)."

    rules_on_arrays = True  # check_design compares columns: a NumPy design is checked without torch

    def check_design(self, params: Tensor, where: Where = "") -> None:
        bad = ~self.feasible(params)
        if bad.any():
            r = first_row(bad)
            a, b = float(params[r, 0]), float(params[r, 1])
            raise ConfigError(
                f"{design_prefix(where, r, params.shape[0])}curve.a={a:g} > curve.b={b:g}: "
                f"allowed 0 <= a <= b <= {self.scenario.rho:g} (m)"
            )

    def feasible(self, params: Tensor) -> Tensor:
        return params[..., 0] <= params[..., 1]

    def project(self, params: Tensor, fixed: frozenset[str] = frozenset()) -> Tensor:
        """a <= b: a is lowered to b, or, when a is fixed (not searched), b raised to a."""
        a, b = params[..., 0], params[..., 1]
        if "a" in fixed and "b" not in fixed:
            b = torch.maximum(a, b)
        elif "a" not in fixed:
            a = torch.minimum(a, b)
        return torch.stack((a, b, *params[..., 2:].unbind(-1)), -1)

    def offsets(self, params: Tensor) -> tuple[Tensor, Tensor]:
        n = self.scenario.N
        tau = self.tau_of(params)[:, None]  # (B, 1)
        i = torch.arange(1, n + 1, dtype=torch.float64, device=params.device)
        zero = torch.zeros(n, dtype=torch.float64, device=params.device)
        delay = i * tau / n if self.schedule in ("delay", "both") else zero
        phase = 2.0 * math.pi * i / n if self.schedule in ("rotate", "both") else zero
        return delay, phase

    def flight_corners(self, params: Tensor) -> Tensor:
        """The quarter joins, every tau/4 (s), where the radial velocity flips (or the UAV jumps)."""
        tau = self.tau_of(params)[:, None]
        return torch.arange(4, dtype=torch.float64, device=params.device) * (tau / 4.0)

    def local_polar(self, params: Tensor, tl: Tensor, derivatives: bool = False) -> Polar:
        a, b, tau = params[..., 0], params[..., 1], self.tau_of(params)
        quarter_s = tau / 4.0
        phase = torch.remainder(tl, tau) / quarter_s  # in [0, 4)
        j = torch.floor(phase).clamp(max=3)
        s = phase - j
        odd = (j == 1.0) | (j == 3.0)
        half_pi = 0.5 * math.pi
        if self.traverse == "continuous":
            sq = torch.where(odd, 1.0 - s, s)  # curve parameter: reversed on quarters 2 and 4
            psi = half_pi * (j + s)
        else:
            sq = s
            # quadrant 1: (pi/2)s; 2: pi - (pi/2)s; 3: pi + (pi/2)s; 4: 2pi - (pi/2)s
            base = torch.where(odd, half_pi * (j + 1.0), half_pi * j)
            psi = base + sign_of(odd, s) * half_pi * s
        r = a + (b - a) * sq
        if not derivatives:  # positions need no derivatives
            return Polar(r, psi)
        continuous = self.traverse == "continuous"
        dq_sign = sign_of(odd, s) if continuous else torch.ones_like(s)
        dpsi_sign = torch.ones_like(s) if continuous else sign_of(odd, s)
        zero = torch.zeros_like(r)
        dr = dq_sign * (b - a) / quarter_s
        dpsi = dpsi_sign * half_pi / quarter_s
        return Polar(r, psi, dr + zero, dpsi + zero, zero, zero)

    def energy_span(self, method: str, params: Tensor) -> Tensor:
        return self.period(params) / 4.0 if method == "eq16" else self.period(params)

    def average_power(self, params: Tensor, method: str = "default", dt: float = 1.0) -> Tensor:
        method, params = self.energy_rows(params, method, dt)
        if method == "exact":
            return self._exact_power(params, dt)

        def power(rows: Tensor, t: Tensor, quarter: Tensor) -> Tensor:
            q = rows[:, :1] + (rows[:, 1:2] - rows[:, :1]) * t / quarter
            return oval_power_eq16(q, 4.0 * quarter, self.scenario)

        return sampled_mean(params, self.energy_span(method, params), dt, True, power)
