"""Spiral (eq. 1-2) and oval (eq. 3-5) trajectory families, batched over designs.

A design is a row of ``params``: ``(k, zeta)`` for the spiral (zeta in radians), ``(a, b)`` in m for
the oval. Every UAV flies the same closed path in its own *local* time ``t - T_i``, rotated by its
phase ``theta_i``. Both families are written in polar form (radius r(t), angle psi(t)) with exact
first and second time derivatives, from which Cartesian positions (m), velocities (m/s) and
accelerations (m/s^2) follow in one shared helper.

Shapes: ``params`` (B, 2); ``t`` (T,) in s; positions (B, N, T, 2).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import torch
from torch import Tensor

from uavrl.errors import ConfigError, check_choice
from uavrl.physics.scenario import Scenario


@dataclass
class Kinematics:
    """Cartesian state on the path: ``pos`` in m, ``vel`` in m/s, ``acc`` in m/s^2, last dim (x, y)."""

    pos: Tensor
    vel: Tensor | None = None
    acc: Tensor | None = None


@dataclass
class Polar:
    """Polar state: radius ``r`` (m), angle ``psi`` (rad) and their time derivatives (per s, per s^2)."""

    r: Tensor
    psi: Tensor
    dr: Tensor | None = None
    dpsi: Tensor | None = None
    d2r: Tensor | None = None
    d2psi: Tensor | None = None

    def to_cartesian(self) -> Kinematics:
        """V = r' e + r psi' e_perp;  A = (r'' - r psi'^2) e + (2 r' psi' + r psi'') e_perp."""
        c, s = torch.cos(self.psi), torch.sin(self.psi)
        pos = torch.stack((self.r * c, self.r * s), dim=-1)
        if self.dr is None:
            return Kinematics(pos)

        def frame(radial: Tensor, tangential: Tensor) -> Tensor:
            return torch.stack((radial * c - tangential * s, radial * s + tangential * c), dim=-1)

        vel = frame(self.dr, self.r * self.dpsi)
        acc = frame(
            self.d2r - self.r * self.dpsi**2,
            2.0 * self.dr * self.dpsi + self.r * self.d2psi,
        )
        return Kinematics(pos, vel, acc)


class Curve(ABC):
    """A trajectory family: N UAVs on one closed path with start offsets T_i and phases theta_i."""

    name: ClassVar[str]
    param_names: ClassVar[tuple[str, str]]

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario

    # ---- schedule -------------------------------------------------------------------------
    @abstractmethod
    def offsets(self) -> tuple[Tensor, Tensor]:
        """Start offsets T_i (s) and rotational phases theta_i (rad), each of shape (N,)."""

    @property
    @abstractmethod
    def period(self) -> float:
        """Time in s after which every UAV is back where it was (one closed cycle)."""

    # ---- one UAV in its local time ----------------------------------------------------------
    @abstractmethod
    def local_polar(self, params: Tensor, tl: Tensor, derivatives: bool = False) -> Polar:
        """Polar state of the un-rotated path at local times ``tl`` (broadcast against params)."""

    @abstractmethod
    def check_params(self, params: Tensor, where: str = "") -> None:
        """Raise ConfigError naming the first parameter out of its allowed range.

        ``where`` prefixes the message and may contain ``{row}`` (the 0-based row index).
        """

    # ---- all UAVs --------------------------------------------------------------------------
    def kinematics(self, params: Tensor, t: Tensor, derivatives: bool = False) -> Kinematics:
        """State of all N UAVs at absolute times ``t``: tensors of shape (B, N, T, 2)."""
        params = torch.as_tensor(params, dtype=t.dtype, device=t.device)
        T_i, theta_i = (x.to(device=t.device, dtype=t.dtype) for x in self.offsets())
        tl = t[None, None, :] - T_i[None, :, None]  # (1, N, T)
        polar = self.local_polar(params[:, None, None, :], tl, derivatives)  # -> (B, N, T)
        polar.psi = polar.psi + theta_i[None, :, None]
        return polar.to_cartesian()

    def positions(self, params: Tensor, t: Tensor) -> Tensor:
        """Positions in m of all N UAVs at times ``t`` (s): shape (B, N, T, 2)."""
        return self.kinematics(params, t).pos

    def describe(self) -> dict[str, str]:
        """The conventions this curve was built with (for reports)."""
        return {}


def _sign(negative: Tensor, like: Tensor) -> Tensor:
    """-1 where ``negative`` else +1, in the dtype of ``like`` (torch.where on floats gives float32)."""
    return 1.0 - 2.0 * negative.to(like.dtype)


def _first_bad(mask: Tensor) -> int:
    return int(torch.nonzero(mask.reshape(-1))[0].item())


def _where(where: str, row: int, batch: int) -> str:
    """Location prefix: ``where`` may hold ``{row}`` (e.g. a CSV line); batches name their row."""
    if where:
        return where.format(row=row)
    return f"design row {row}: " if batch > 1 else ""


def _raise_param(where: str, key: str, row: int, value: float, allowed: str, batch: int) -> None:
    raise ConfigError(f"{_where(where, row, batch)}curve.{key}={value:g} is out of range: allowed {allowed}")


class Spiral(Curve):
    """Eq. (1)-(2): r = rho sqrt(u), psi = zeta u^(1/(2k)) + theta_i, u = (t - T_i)/tau on a leg.

    ``wrap`` says what happens after a UAV reaches the edge (u = 1):

    * ``period4``: back along Q, out along -Q, back again; local time modulo 4 tau (continuous).
    * ``period2``: out and back along Q only; modulo 2 tau (continuous).
    * ``sawtooth``: always outbound, jumping back to the centre; modulo tau.

    The "- k tau" inside the root of eq. (2) is dropped: the text gives radius rho sqrt(t/tau).
    T_i = i tau/(N+1) and theta_i = 2 pi (i-1)/N, i = 1..N, as in the paper.
    """

    name = "spiral"
    param_names = ("k", "zeta")
    wraps: ClassVar[dict[str, int]] = {"period4": 4, "period2": 2, "sawtooth": 1}

    def __init__(self, scenario: Scenario, wrap: str = "period4") -> None:
        super().__init__(scenario)
        self.wrap = check_choice("curve.wrap", wrap, self.wraps)

    def offsets(self) -> tuple[Tensor, Tensor]:
        n, tau = self.scenario.N, self.scenario.tau
        i = torch.arange(1, n + 1, dtype=torch.float64)
        return i * tau / (n + 1), 2.0 * math.pi * (i - 1) / n

    @property
    def period(self) -> float:
        return self.wraps[self.wrap] * self.scenario.tau

    def describe(self) -> dict[str, str]:
        return {"wrap": self.wrap}

    def check_params(self, params: Tensor, where: str = "") -> None:
        params = torch.as_tensor(params, dtype=torch.float64).reshape(-1, 2)
        k, zeta = params[:, 0], params[:, 1]
        b = params.shape[0]
        for key, col, bad, allowed in (
            ("k", k, ~(k > 0) | ~torch.isfinite(k), "> 0"),
            ("zeta", zeta, ~(zeta >= 0) | ~torch.isfinite(zeta), ">= 0 (radians)"),
        ):
            if bad.any():
                r = _first_bad(bad)
                _raise_param(where, key, r, float(col[r]), allowed, b)

    def leg_polar(self, params: Tensor, u: Tensor, du_dt: Tensor | float, derivatives: bool) -> Polar:
        """Polar state at leg fraction ``u`` in [0, 1] moving with du/dt = ``du_dt`` (1/s)."""
        k, zeta = params[..., 0], params[..., 1]
        rho = self.scenario.rho
        alpha = 0.5 / k
        ua = u**alpha
        r = rho * torch.sqrt(u)
        psi = zeta * ua
        if not derivatives:
            return Polar(r, psi)
        # d/du of r and psi; u > 0 required (the radial speed ~ 1/sqrt(u) is infinite at the centre)
        r_u = 0.5 * rho / torch.sqrt(u)
        r_uu = -0.25 * rho / u**1.5
        psi_u = zeta * alpha * ua / u
        psi_uu = zeta * alpha * (alpha - 1.0) * ua / u**2
        return Polar(r, psi, r_u * du_dt, psi_u * du_dt, r_uu * du_dt**2, psi_uu * du_dt**2)

    def local_polar(self, params: Tensor, tl: Tensor, derivatives: bool = False) -> Polar:
        tau = self.scenario.tau
        phase = torch.remainder(tl, self.period) / tau  # in [0, legs)
        leg = torch.floor(phase).clamp(max=self.wraps[self.wrap] - 1)
        frac = phase - leg
        if self.wrap == "sawtooth":
            back, mirrored = torch.zeros_like(leg, dtype=torch.bool), torch.zeros_like(leg, dtype=torch.bool)
        else:
            back = torch.remainder(leg, 2) == 1  # legs 1 and 3 run from the edge to the centre
            mirrored = leg >= 2  # legs 2 and 3 fly -Q, i.e. the path turned by pi
        u = torch.where(back, 1.0 - frac, frac)
        du_dt = _sign(back, tl) / tau
        polar = self.leg_polar(params, u, du_dt, derivatives)
        polar.psi = polar.psi + math.pi * mirrored
        return polar


class Oval(Curve):
    """Eq. (3)-(5): q = a + (b - a) s on each quarter of tau/4, reflected into the four quadrants.

    ``traverse``:

    * ``continuous``: quarters 2 and 4 run in reverse, so the closed curve is continuous: the
      angle is 2 pi t/tau throughout and the radius a triangle wave between a and b.
    * ``jump``: eq. (5) literally, with the same s in each quarter (the UAV jumps between quarters).

    ``schedule`` places the N copies:

    * ``delay``: UAV i at Z(t - T_i), T_i = i tau/N, on one common curve.
    * ``rotate``: copies rotated by theta_i = 2 pi i/N, all starting together.
    * ``both``: eq. (4) as written, delayed *and* rotated. With the continuous traverse the angle of
      Z is 2 pi t/tau, so delay and rotation cancel: all N UAVs sit on one rotating ray (at
      different radii; for a ring a = b they coincide).
    """

    name = "oval"
    param_names = ("a", "b")
    schedules: ClassVar[tuple[str, ...]] = ("delay", "rotate", "both")
    traverses: ClassVar[tuple[str, ...]] = ("continuous", "jump")

    def __init__(self, scenario: Scenario, schedule: str = "delay", traverse: str = "continuous") -> None:
        super().__init__(scenario)
        self.schedule = check_choice("curve.schedule", schedule, self.schedules)
        self.traverse = check_choice("curve.traverse", traverse, self.traverses)

    def offsets(self) -> tuple[Tensor, Tensor]:
        n, tau = self.scenario.N, self.scenario.tau
        i = torch.arange(1, n + 1, dtype=torch.float64)
        delay = i * tau / n if self.schedule in ("delay", "both") else torch.zeros(n, dtype=torch.float64)
        phase = 2.0 * math.pi * i / n if self.schedule in ("rotate", "both") else torch.zeros(n, dtype=torch.float64)
        return delay, phase

    @property
    def period(self) -> float:
        return self.scenario.tau

    def describe(self) -> dict[str, str]:
        return {"schedule": self.schedule, "traverse": self.traverse}

    def check_params(self, params: Tensor, where: str = "") -> None:
        params = torch.as_tensor(params, dtype=torch.float64).reshape(-1, 2)
        a, b = params[:, 0], params[:, 1]
        rho = self.scenario.rho
        n = params.shape[0]
        for key, col, bad, allowed in (
            ("a", a, ~(a >= 0) | ~torch.isfinite(a), ">= 0 (m)"),
            ("b", b, ~(b <= rho) | ~torch.isfinite(b), f"<= scenario.rho = {rho:g} (m)"),
        ):
            if bad.any():
                r = _first_bad(bad)
                _raise_param(where, key, r, float(col[r]), allowed, n)
        bad = a > b
        if bad.any():
            r = _first_bad(bad)
            raise ConfigError(
                f"{_where(where, r, n)}curve.a={float(a[r]):g} > curve.b={float(b[r]):g}: allowed 0 <= a <= b <= {rho:g} (m)"
            )

    def local_polar(self, params: Tensor, tl: Tensor, derivatives: bool = False) -> Polar:
        a, b = params[..., 0], params[..., 1]
        quarter_s = self.scenario.tau / 4.0
        phase = torch.remainder(tl, self.scenario.tau) / quarter_s  # in [0, 4)
        j = torch.floor(phase).clamp(max=3)
        s = phase - j
        odd = torch.remainder(j, 2) == 1
        half_pi = 0.5 * math.pi
        if self.traverse == "continuous":
            sq = torch.where(odd, 1.0 - s, s)  # curve parameter: reversed on quarters 2 and 4
            psi = half_pi * (j + s)
            dq_sign = _sign(odd, s)
            dpsi_sign = torch.ones_like(s)
        else:
            sq = s
            # quadrant 1: (pi/2)s; 2: pi - (pi/2)s; 3: pi + (pi/2)s; 4: 2pi - (pi/2)s
            base = torch.where(odd, half_pi * (j + 1.0), half_pi * j)
            dpsi_sign = _sign(odd, s)
            psi = base + dpsi_sign * half_pi * s
            dq_sign = torch.ones_like(s)
        r = a + (b - a) * sq
        if not derivatives:
            return Polar(r, psi)
        zero = torch.zeros_like(r)
        dr = dq_sign * (b - a) / quarter_s
        dpsi = dpsi_sign * half_pi / quarter_s
        return Polar(r, psi, dr + zero, dpsi + zero, zero, zero)


CURVES: dict[str, type[Curve]] = {"spiral": Spiral, "oval": Oval}


def make_curve(name: str, scenario: Scenario, **options: str) -> Curve:
    """Build a curve by registry name with its convention options (``wrap``, ``schedule``, ...)."""
    check_choice("curve", name, CURVES)
    return CURVES[name](scenario, **options)
