"""Spiral family, eq. (1)-(2): r = rho sqrt(u), psi = zeta u^(1/(2k)) + theta_i with u = (t - T_i)/tau on a leg.

Design (k, zeta, tau): k > 0 is the radial exponent of Q_s(s) = rho s^k e(zeta s), zeta >= 0 (rad)
the total turn of one leg, tau > 0 (s) the time of one leg. ``wrap`` says what happens after a UAV reaches the edge (u = 1):

* ``period4``: back along Q, out along -Q, back again; local time modulo 4 tau (continuous).
* ``period2``: out and back along Q only; modulo 2 tau (continuous).
* ``sawtooth``: always outbound, jumping back to the centre; modulo tau.

The "- k tau" inside the root of eq. (2) is dropped: the text gives radius rho sqrt(t/tau).
T_i = i tau/(N+1) (each design's own tau) and theta_i = 2 pi (i-1)/N, i = 1..N, as in the paper.

Energy methods (each sampled every ``energy.dt`` s at t = dt, 2 dt, ..., tau of one outbound leg):

* ``cycle`` (default): eq. (8) without m A.V, which integrates to zero over the closed 4 tau cycle.
  Still grows like 1/sqrt(dt) through c1|V|^3 near the centre: the spiral family itself needs
  unbounded speed there, so dt acts as a stated regulariser.
* ``leg``: the same samples with m A.V (= eq. 13), as the paper appears to do. That term is d/dt of
  the kinetic energy m|V|^2/2, infinite at the centre (radial speed rho/(2 sqrt(t tau))), so the leg
  mean tends to -infinity like -1/dt as dt -> 0.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavrl.core.lazy import lazy_import
from uavrl.physics.curves.base import Curve, Param, Polar, sampled_mean
from uavrl.physics.curves.registry import register_curve
from uavrl.physics.energy import power_eq8

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor


@register_curve
class Spiral(Curve):
    """Eq. (1)-(2), with the ``wrap`` conventions of the module docstring."""

    name = "spiral"
    params = (
        Param("k", 0.77, box=(0.3, 1.2), low=0.0, low_open=True, doc="radial exponent of Q_s(s) = rho s^k e(zeta s)"),
        Param("zeta", 13.4163, box=(0.0, 70.0), unit="rad", low=0.0, doc="total turn of one leg"),
    )
    options = {"wrap": ("period4", "period2", "sawtooth")}
    energy_methods = ("cycle", "leg")
    open_methods = ("leg",)  # the open outbound leg's m A.V term: below the level-flight floor (docs/conventions.md)
    doc = "Table 2's P1 optimum is the default design (k = 0.77, zeta = 4.2705 pi)."
    LEGS = {"period4": 4, "period2": 2, "sawtooth": 1}

    def offsets(self, params: Tensor) -> tuple[Tensor, Tensor]:
        n = self.scenario.N
        tau = self.tau_of(params)[:, None]  # (B, 1)
        i = torch.arange(1, n + 1, dtype=torch.float64, device=params.device)
        return i * tau / (n + 1), 2.0 * math.pi * (i - 1) / n

    def period(self, params: Tensor) -> Tensor:
        return self.LEGS[self.wrap] * super().period(params)

    def flight_corners(self, params: Tensor) -> Tensor:
        """The leg ends: the centre and the rim, every tau (s), where the path turns back or jumps."""
        tau = self.tau_of(params)[:, None]
        legs = torch.arange(self.LEGS[self.wrap], dtype=torch.float64, device=params.device)
        return legs * tau

    def leg_polar(self, params: Tensor, u: Tensor, du_dt: Tensor | float, derivatives: bool) -> Polar:
        """Polar state at leg fraction ``u`` in [0, 1] moving with du/dt = ``du_dt`` (1/s)."""
        k, zeta = params[..., 0], params[..., 1]
        rho = self.scenario.rho
        alpha = 0.5 / k
        ua = u**alpha
        r = torch.sqrt(u).mul_(rho)
        if not derivatives:
            return Polar(r, ua.mul_(zeta))
        psi = zeta * ua
        # d/du of r and psi; u > 0 required (the radial speed ~ 1/sqrt(u) is infinite at the centre)
        r_u = 0.5 * rho / torch.sqrt(u)
        r_uu = -0.25 * rho / u**1.5
        psi_u = zeta * alpha * ua / u
        psi_uu = zeta * alpha * (alpha - 1.0) * ua / u**2
        return Polar(r, psi, r_u * du_dt, psi_u * du_dt, r_uu * du_dt**2, psi_uu * du_dt**2)

    def local_polar(self, params: Tensor, tl: Tensor, derivatives: bool = False) -> Polar:
        tau = self.tau_of(params)
        legs = self.LEGS[self.wrap]
        phase = torch.remainder(tl, legs * tau).div_(tau)  # in [0, legs]
        leg = torch.floor(phase).clamp_(max=legs - 1)
        frac = phase.sub_(leg)  # in [0, 1]
        # legs 1 and 3 run from the edge to the centre: back = 1.0 there, else 0.0; u = |frac - back|
        # is 1 - frac on them exactly (a - b = -(b - a) in IEEE arithmetic) and frac elsewhere
        back = torch.remainder(leg, 2.0) if legs > 1 else torch.zeros_like(leg)
        du_dt = (1.0 - 2.0 * back) / tau if derivatives else 0.0  # positions need no derivatives
        polar = self.leg_polar(params, frac.sub_(back).abs_(), du_dt, derivatives)
        if legs == 4:  # legs 2 and 3 fly -Q, i.e. the path turned by pi (a float64 pi)
            polar.psi = polar.psi.add_(leg.ge_(2.0), alpha=math.pi)
        return polar

    def energy_span(self, method: str, params: Tensor) -> Tensor:
        return self.tau_of(self.complete(params).reshape(-1, self.dim))  # one outbound leg

    def average_power(self, params: Tensor, method: str = "default", dt: float = 1.0) -> Tensor:
        method, params = self.energy_rows(params, method, dt)

        def power(rows: Tensor, t: Tensor, tau: Tensor) -> Tensor:
            kin = self.leg_polar(rows[:, None, :], t / tau, 1.0 / tau, derivatives=True).to_cartesian()
            return power_eq8(kin, self.scenario, kinetic=(method == "leg"))

        return sampled_mean(params, self.energy_span(method, params), dt, False, power)
