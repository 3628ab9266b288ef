"""Network and airframe constants of the paper's Table 1, with derived quantities.

Every field maps one to one onto ``conf/scenario/*.yaml``. Units: seconds (s), metres (m),
kilograms (kg), m/s^2, decibels (dB) for the SNR values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavrl.errors import check_range


@dataclass(frozen=True)
class Scenario:
    """Table 1 of the paper.

    Attributes:
        N: number of UAVs.
        tau: period parameter tau in s (one outbound spiral leg, one oval lap).
        rho: cell radius in m.
        H: UAV altitude in m.
        gamma0_db: reference received SNR gamma_0 in dB (at 1 m).
        gamma_db: received-SNR threshold gamma in dB.
        c1: parasitic-drag coefficient of eq. (7) in kg/m (P = c1 v^3 in W).
        c2: induced-drag coefficient of eq. (7) in kg m^3/s^4 (P = c2 / v in W).
        m: UAV mass in kg.
        g: gravitational acceleration in m/s^2.
    """

    N: int = 5
    tau: float = 1000.0
    rho: float = 4000.0
    H: float = 100.0
    gamma0_db: float = 70.0
    gamma_db: float = 0.1
    c1: float = 0.00092
    c2: float = 2250.0
    m: float = 10.0
    g: float = 9.81

    def __post_init__(self) -> None:
        check_range("scenario.N", self.N, low=1, integer=True)
        check_range("scenario.tau", self.tau, low=0.0, low_open=True)
        check_range("scenario.rho", self.rho, low=0.0, low_open=True)
        check_range("scenario.H", self.H, low=0.0)
        check_range("scenario.gamma0_db", self.gamma0_db)
        check_range("scenario.gamma_db", self.gamma_db)
        check_range("scenario.c1", self.c1, low=0.0, low_open=True)
        check_range("scenario.c2", self.c2, low=0.0, low_open=True)
        check_range("scenario.m", self.m, low=0.0)
        check_range("scenario.g", self.g, low=0.0, low_open=True)
        if self.coverage_radius_sq <= 0.0:
            raise_radius(self)

    @property
    def gamma0(self) -> float:
        """gamma_0 as a linear power ratio (SNR at 1 m)."""
        return 10.0 ** (self.gamma0_db / 10.0)

    @property
    def gamma(self) -> float:
        """SNR threshold gamma as a linear power ratio."""
        return 10.0 ** (self.gamma_db / 10.0)

    @property
    def coverage_radius_sq(self) -> float:
        """R^2 = gamma_0 / gamma - H^2 in m^2: SNR of eq. (10) >= gamma iff d^2 <= R^2."""
        return self.gamma0 / self.gamma - self.H**2

    @property
    def coverage_radius(self) -> float:
        """Horizontal coverage radius R in m."""
        return math.sqrt(self.coverage_radius_sq)

    @property
    def level_flight_speed(self) -> float:
        """Speed in m/s minimising level-flight power c1 v^3 + c2 / v."""
        return (self.c2 / (3.0 * self.c1)) ** 0.25

    @property
    def level_flight_min_power(self) -> float:
        """min_v (c1 v^3 + c2 / v) in W: no closed cycle can average less (eq. 8)."""
        v = self.level_flight_speed
        return self.c1 * v**3 + self.c2 / v


def raise_radius(s: Scenario) -> None:
    from uavrl.errors import ConfigError

    raise ConfigError(
        f"scenario.gamma0_db={s.gamma0_db} with scenario.gamma_db={s.gamma_db} and scenario.H={s.H}: "
        "no ground point can reach the SNR threshold; need gamma0/gamma > H^2"
    )
