"""Network and airframe constants of the paper's Table 1, with derived quantities.

The flight period tau of Table 1 is a design parameter of every family (``curve.tau``,
:data:`uavrl.physics.curves.base.TAU`), and the time over which coverage is measured is
``coverage.horizon``; neither is a scenario constant.

Every field maps one to one onto ``conf/scenario/*.yaml``. Units: seconds (s), metres (m),
kilograms (kg), m/s^2, decibels (dB) for the SNR values. The ranges keep the model's numbers
finite: SNRs within +-300 dB (10^+-30), a cell between 1 m and 10 000 km, an altitude below 100 km,
drag coefficients within nine orders of magnitude either side of Table 1's airframe (c1 in [1e-6, 1e3]
kg/m, c2 in [1e-3, 1e12] kg m^3/s^4: the level-flight speed (c2 / 3 c1)^(1/4) stays within 0.03 m/s
and 25 km/s) and gravity between 0.1 and 100 m/s^2 (eq. (8) divides by g^2; a load factor needs a
weight). A threshold far below gamma_0 / rho^2 is legal: its coverage radius is astronomically large
and every point is covered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavrl.core.errors import ConfigError
from uavrl.core.settings import Settings, setting

THRESHOLDS = ("snr", "rate")

RIM_RTOL = 1e-9
"""Relative slack of the cell's rim: a path on the rim, r = rho, is inside (within rho (1 + RIM_RTOL) m)."""

MAX_PROXIMITY_UAVS = 8
"""The largest fleet ``scenario.assignment=proximity`` serves (S(8, 4) = 1701 partitions per sample)."""


@dataclass(frozen=True)
class Scenario(Settings):
    """Table 1 of the paper (``scenario.*``)."""

    section = "scenario"

    N: int = setting(5, doc="number of UAVs", ge=1, le=10_000, integer=True)
    rho: float = setting(4000.0, doc="cell radius", unit="m", ge=1.0, le=1e7)
    H: float = setting(100.0, doc="UAV altitude", unit="m", ge=0.0, le=1e5)
    gamma0_db: float = setting(70.0, doc="reference received SNR at 1 m", unit="dB", ge=-300.0, le=300.0)
    gamma_db: float = setting(0.1, doc="received-SNR threshold", unit="dB", ge=-300.0, le=300.0)
    c1: float = setting(0.00092, doc="parasitic-drag coefficient of eq. (7): P = c1 v^3", unit="kg/m", ge=1e-6, le=1e3)
    c2: float = setting(
        2250.0, doc="induced-drag coefficient of eq. (7): P = c2 / v", unit="kg m^3/s^4", ge=1e-3, le=1e12
    )
    m: float = setting(10.0, doc="UAV mass", unit="kg", ge=0.0)
    g: float = setting(
        9.81, doc="gravity (not in Table 1; 9.81 gives the ring's 104.15 W)", unit="m/s^2", ge=0.1, le=100.0
    )
    channels: tuple[int, ...] | None = setting(
        None,
        optional=True,
        doc="the channel of each UAV, labels 0 .. N-1; null: each its own "
        "(the paper's orthogonal case); [0,0,0,0,0]: full reuse",
    )
    threshold: str = setting(
        "snr",
        choices=THRESHOLDS,
        doc="snr: the SINR threshold is gamma | rate: a rate requirement over the band split "
        "equally among the K channels in use, gamma_K = 2^(r K) - 1, r = log2(1 + gamma)/N",
    )
    assignment: str = setting(
        "static",
        choices=("static", "proximity"),
        doc="static: each UAV keeps its channel of scenario.channels | proximity: the K channels "
        "given out anew at every sample, the closest co-channel UAVs as far apart as possible",
    )

    def __post_init__(self) -> None:
        ch = self.channels
        if ch is not None and not isinstance(ch, tuple):  # from a config: a list, kept as a tuple (hashable)
            if isinstance(ch, (str, bytes)) or not hasattr(ch, "__iter__"):
                raise ConfigError(f"scenario.channels={ch!r}: allowed null or a list of scenario.N channel labels")
            object.__setattr__(self, "channels", tuple(ch))
        super().__post_init__()

    def check(self) -> None:
        if self.channels is not None:
            shown = f"scenario.channels={list(self.channels)}"
            if len(self.channels) != self.N:
                raise ConfigError(f"{shown}: one channel per UAV, allowed a list of scenario.N = {self.N} labels")
            for c in self.channels:
                if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < self.N:
                    raise ConfigError(
                        f"{shown}: {c!r} is not a channel label: allowed integers 0 .. {self.N - 1} "
                        f"(at most as many channels as UAVs)"
                    )
        if self.assignment == "proximity":
            if self.channels is None:
                raise ConfigError(
                    "scenario.assignment=proximity gives out the K channels of scenario.channels anew at "
                    "every sample; scenario.channels=null gives each UAV its own: allowed a list of "
                    "scenario.N labels"
                )
            if self.N > MAX_PROXIMITY_UAVS:
                raise ConfigError(
                    f"scenario.assignment=proximity with scenario.N={self.N}: allowed fleets of 1 .. "
                    f"{MAX_PROXIMITY_UAVS} UAVs (every partition into K channels is scored at each sample)"
                )
        if not self.coverage_radius_sq > 0.0:
            raise ConfigError(
                f"scenario.gamma0_db={self.gamma0_db:g} with scenario.gamma_db={self.gamma_db:g} and "
                f"scenario.H={self.H:g}: no ground point reaches the SNR threshold; need gamma0/gamma > H^2"
            )

    @property
    def gamma0(self) -> float:
        """gamma_0 as a linear power ratio (SNR at 1 m)."""
        return 10.0 ** (self.gamma0_db / 10.0)

    @property
    def gamma(self) -> float:
        """SNR threshold gamma as a linear power ratio."""
        return 10.0 ** (self.gamma_db / 10.0)

    @property
    def n_channels(self) -> int:
        """K, the number of channels in use (N with orthogonal channels)."""
        return self.N if self.channels is None else len(set(self.channels))

    @property
    def reuse(self) -> bool:
        """Whether some UAVs share a channel (then the SINR, not the SNR, decides coverage)."""
        return self.n_channels < self.N

    @property
    def rate_bits(self) -> float:
        """r in bit/s/Hz of the whole band: the rate requirement that K = N channels meet at gamma."""
        return math.log1p(self.gamma) / (self.N * math.log(2.0))

    @property
    def gamma_eff(self) -> float:
        """The SINR threshold in force (linear): gamma (``threshold=snr``), or gamma_K = 2^(r K) - 1
        (``threshold=rate``; K = N gives gamma). Computed as expm1(log1p(gamma) K / N), which keeps
        gamma_K ~ gamma K / N for thresholds far below 1 (2^(r K) - 1 rounds them to 0)."""
        if self.threshold == "snr" or self.n_channels == self.N:
            return self.gamma
        return math.expm1(math.log1p(self.gamma) * self.n_channels / self.N)

    @property
    def coverage_radius_sq(self) -> float:
        """R^2 = gamma_0 / gamma - H^2 in m^2 (with the threshold in force, :attr:`gamma_eff`): SNR of
        eq. (10) >= gamma iff d^2 <= R^2. With shared channels a point needs d^2 <= R^2 to the serving
        UAV and more (:mod:`uavrl.physics.interference`)."""
        return self.gamma0 / self.gamma_eff - self.H**2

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
