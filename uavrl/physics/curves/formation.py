"""Formation family: every UAV circles the cell's centre (``curve=formation``).

Design (r, turns, tau): UAV i flies the circle of radius r (m) about the centre, ``turns`` laps per
tau s (the sign its direction: + anticlockwise), starting at the angle theta_i = 2 pi i / N. The
default is one ring of N equally spaced UAVs. With ``curve.per_uav`` every UAV gets its own values:

* ``per_uav=[r,theta]`` (``curve.search=[r,theta,tau]``, D = 2N + 1): a **rigidly rotating
  formation**: N positions in the frame turning once per tau (radius r_i, angle theta_i) and the
  period. Because the cell is round, a formation that covers it once covers it at every instant
  (:mod:`uavrl.physics.certificate` decides that exactly, without a grid).
* ``per_uav=[r,turns,theta]``: **concentric rings at their own speeds**: a ring is the UAVs of one
  radius and one ``turns``; a ring of one UAV at a small radius is a UAV circling the centre. Each
  UAV's turns must then be a whole number, so that the fleet repeats every tau / gcd(turns) (the
  period; a search that moves them off whole numbers finds such designs infeasible).

With one ``turns`` for all the fleet repeats every tau / |turns|.

Each UAV flies a steady circle, so everything is in closed form: speed v = 2 pi |turns| r / tau,
normal acceleration v^2 / r, load factor sqrt(1 + (v^2 / (r g))^2), and the power of eq. (8) with
that centripetal acceleration (Zeng & Zhang 2017; the paper's eq. (16) for a ring),
c1 v^3 + c2 / v (1 + v^4 / (g^2 r^2)), the same at every instant; ``exact`` samples eq. (8) on the
true motion (a cross-check: equal to rounding).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from uavrl.core.errors import ConfigError
from uavrl.core.lazy import lazy_import
from uavrl.physics.curves.base import TAU, Curve, Param, Polar, Where, design_prefix, first_row
from uavrl.physics.curves.registry import register_curve
from uavrl.physics.energy import oval_power_eq16
from uavrl.physics.scenario import Scenario

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

MAX_TURNS = 16.0
"""Laps per period a UAV may fly (either way): beyond, a 100 s period at the rim is > 4000 m/s."""


@register_curve
class Formation(Curve):
    """Circles about the cell's centre: radius, laps per period, phase (module docstring)."""

    name = "formation"
    params = (
        Param(
            "r",
            2400.0,
            box=(50.0, 4000.0),
            unit="m",
            low=0.0,
            low_open=True,
            high="rho",
            doc="radius of the UAV's circle about the cell's centre",
        ),
        Param(
            "turns",
            1.0,
            box=(-4.0, 4.0),
            low=-MAX_TURNS,
            high=MAX_TURNS,
            doc="laps per period (sign: direction, + anticlockwise; 0 is refused: a fixed wing cannot hover)",
        ),
        dataclasses.replace(TAU, default=500.0, doc="the period the laps are counted in (default: 30.2 m/s at r)"),
    )
    energy_methods = ("closed", "exact")
    plan_default = False
    doc = "One ring of N equally spaced UAVs at r = 2400 m, one lap per tau."

    def __init__(self, scenario: Scenario, per_uav: Sequence[str] = (), **options: float | str) -> None:
        super().__init__(scenario, per_uav, **options)
        if self._family is not None and "turns" in self.per_uav:  # whole laps, so the fleet repeats
            check_uav, feasible_uav = self.check_design, self.feasible

            def check(params: Tensor, where: Where = "") -> None:
                check_uav(params, where)
                bad = ~self._whole_turns(params)
                if bad.any():
                    i = first_row(bad)
                    turns = ", ".join(f"{float(t):g}" for t in self._turns(params)[i])
                    raise ConfigError(
                        f"{design_prefix(where, i, params.shape[0])}curve.turns of each UAV = [{turns}]: "
                        "with curve.per_uav=[turns] allowed whole numbers of laps per tau (the fleet "
                        "then repeats every tau / gcd)"
                    )

            self.check_design = check  # type: ignore[method-assign]
            self.rules_on_arrays = False  # type: ignore[misc]  # the whole-turns rule reads torch rows
            self.feasible = lambda params: feasible_uav(params) & self._whole_turns(params)  # type: ignore[method-assign]

    rules_on_arrays = True  # check_design compares columns: a NumPy design is checked without torch

    def check_design(self, params: Tensor, where: Where = "") -> None:
        bad = ~self.feasible(params)
        if bad.any():
            i = first_row(bad)
            raise ConfigError(
                f"{design_prefix(where, i, params.shape[0])}curve.turns={float(params[i, 1]):g}: a fixed "
                f"wing cannot hover: allowed 0 < |turns| <= {MAX_TURNS:g}"
            )

    def feasible(self, params: Tensor) -> Tensor:
        return params[..., 1] != 0

    def _turns(self, params: Tensor) -> Tensor:
        """(B, N) laps per period of each UAV of designs (B, D)."""
        params = params.reshape(-1, self.dim)
        if self._family is None:
            return params[:, 1:2].expand(-1, self.scenario.N)
        return torch.stack([self.uav_rows(params, i)[:, 1] for i in range(self.scenario.N)], -1)

    def _whole_turns(self, params: Tensor) -> Tensor:
        t = self._turns(params)
        return (t == torch.round(t)).all(-1).reshape(params.shape[:-1])

    def period(self, params: Tensor) -> Tensor:
        """(B,): tau / |turns| with one turns for all; with each UAV its own (whole) turns, tau / their gcd."""
        params = self.complete(params).reshape(-1, self.dim)
        tau, turns = self.tau_of(params), self._turns(params).abs()
        if self._family is None or "turns" not in self.per_uav:
            return tau / turns[:, 0]
        whole = torch.round(turns).to(torch.long).clamp_min(1)
        common = whole[:, 0]
        for i in range(1, whole.shape[1]):
            common = torch.gcd(common, whole[:, i])
        return torch.where(self._whole_turns(params), tau / common.to(tau.dtype), tau)

    def offsets(self, params: Tensor) -> tuple[Tensor, Tensor]:
        n = self.scenario.N
        i = torch.arange(1, n + 1, dtype=torch.float64, device=params.device)
        return torch.zeros(n, dtype=torch.float64, device=params.device), 2.0 * math.pi * i / n

    def local_polar(self, params: Tensor, tl: Tensor, derivatives: bool = False) -> Polar:
        r, turns, tau = params[..., 0], params[..., 1], self.tau_of(params)
        rate = 2.0 * math.pi * turns / tau  # rad/s
        psi = rate * tl
        r = r + torch.zeros_like(psi)
        if not derivatives:
            return Polar(r, psi)
        zero = torch.zeros_like(psi)
        return Polar(r, psi, zero, rate + zero, zero, zero)

    def circling(self, params: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """One design (1, D): every UAV's position at t = 0 (N, 2) in m, its laps per period (N,) and
        direction (N,): what :func:`uavrl.physics.certificate.certify` reads (every design of this
        family circles the centre)."""
        params = self.complete(params).reshape(-1, self.dim)
        if params.shape[0] != 1:
            raise ValueError("circling reads one design")
        start = self.kinematics(params, torch.zeros(1, dtype=params.dtype)).pos[0, :, 0]  # (N, 2)
        turns = self._turns(params)[0]
        return start.clone(), turns.abs().to(torch.float64), torch.sign(turns).to(torch.float64)

    def flight_corners(self, params: Tensor) -> Tensor:
        """No corners (B, 0): a steady circle is smooth all round (its speed, load factor and radius
        are constant, so the flight envelope's knots read them at once)."""
        return torch.zeros(params.reshape(-1, self.dim).shape[0], 0, dtype=torch.float64, device=params.device)

    def tau_within_limits(
        self, params: Tensor, v_min: float, v_max: float, load_max: float
    ) -> tuple[float, float] | None:
        """Closed form: UAV i flies at v_i = L_i / tau, L_i = 2 pi |turns_i| r_i (m per period), with
        load factor sqrt(1 + (v_i^2 / (r_i g))^2); so v_min <= v_i <= min(v_max, sqrt(r_i g sqrt(load_max^2 - 1)))
        for every i holds for tau in [max_i L_i / cap_i, min_i L_i / v_min] (s)."""
        params = self.complete(params).reshape(-1, self.dim)[:1]
        if self._family is None:
            radii = params[:, 0:1].expand(-1, self.scenario.N)
        else:
            radii = torch.stack([self.uav_rows(params, i)[:, 0] for i in range(self.scenario.N)], -1)
        lap = 2.0 * math.pi * self._turns(params).abs() * radii  # (1, N) m
        bend = math.sqrt(max(load_max**2 - 1.0, 0.0)) * self.scenario.g  # the largest v^2 / r (m/s^2)
        cap = torch.clamp(torch.sqrt(radii * bend), max=v_max)
        return float((lap / cap).max()), float((lap / v_min).min())

    def speed(self, params: Tensor) -> Tensor:
        """(B,) speed in m/s of each design's UAV (one family row)."""
        return 2.0 * math.pi * params[..., 1].abs() * params[..., 0] / self.tau_of(params)

    def average_power(self, params: Tensor, method: str = "default", dt: float = 1.0) -> Tensor:
        method, params = self.energy_rows(params, method, dt)
        if method == "exact":
            return self._exact_power(params, dt)
        # eq. (16) for a ring of radius r flown once per tau / |turns| (eq. 8 with v^2/r, constant)
        return oval_power_eq16(params[:, 0], self.tau_of(params) / params[:, 1].abs(), self.scenario)
