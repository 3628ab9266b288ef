"""The planner's settings: ``plan.*`` (which cells, which caps, which families) and ``cell.*`` (one
cell's scenario, set by the planner's sweeps), and how a cell becomes a :class:`Scenario`.

A *cell* is one scenario of the grid: N UAVs, a service requirement (an SNR threshold in dB, or a
rate in bit/s/Hz of the whole band), a channel count K (0: every UAV its own channel, the paper's
orthogonal case; K >= 1: UAV i on channel i mod K, so K = 1 is full reuse), a cell radius rho and an
altitude H. The other scenario constants (gamma0, the airframe) come from ``scenario.*``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from uavrl.core.errors import ConfigError, check_once
from uavrl.configuration.experiment import CurveConfig, seed_setting
from uavrl.physics.scenario import Scenario
from uavrl.core.settings import Rule, Settings, rule_of, same_range, setting

MODES = ("snr", "rate")
RINGS = "rings"
"""The plan's family of two concentric rings at their own speeds (curve=formation, per-UAV radius,
laps and angle, ``pareto.method=rings``): a construction, not a grid over a family's own parameters."""
RINGS_FROM = 2
"""The fewest UAVs the rings fly (an inner ring and an outer one)."""
ASSIGNMENTS = ("roundrobin", "all", "proximity")
PROXIMITY = "proximity"
"""``cell.assignment`` (and ``plan.assignments``) of channels given out by proximity at every sample."""
ASSIGNMENT_TEXT = {
    "roundrobin": "UAV i on channel i mod K",
    "all": "every partition into K channels",
    "proximity": "the K channels given out by proximity at every sample",
}
"""How PLAN.md states ``plan.assignments``."""
MAX_ENUMERATED = 7
"""The largest fleet whose channel partitions ``plan.assignments=all`` enumerates (Bell(7) = 877)."""
CELL_KEYS = ("N", "rho", "H", "gamma_db", "threshold", "channels", "assignment")
"""The scenario keys a cell sets (``scenario.<key>`` on a plan's command line is refused)."""


MAX_UAVS = 30
"""The largest fleet a plan takes: the largest the shipped covers reach (``uavrl/data/covers.json``,
N = 1 .. 30), so that every cell on own channels with an SNR requirement has its formation
(:func:`uavrl.physics.formations.formation_of`); the native kernels' UAV masks would take 64."""


def _bits(db: float) -> float:
    """log2(1 + gamma) in bit/s/Hz for an SNR of ``db`` dB (exact for gamma far below 1)."""
    return math.log1p(10.0 ** (db / 10.0)) / math.log(2.0)


def requirement_rule(mode: str, n_low: int, n_high: int) -> Rule:
    """What a requirement may be for fleets of ``n_low`` .. ``n_high`` UAVs: an SNR threshold within
    ``scenario.gamma_db``'s range (mode snr, dB), or a rate r whose SNR gamma = 2^(r N) - 1 over N own
    channels lies within that range for every such N (mode rate, bit/s/Hz of the band)."""
    db = rule_of(Scenario, "gamma_db")
    if mode == "snr":
        return db
    return Rule("rate requirement", "bit/s/Hz", ge=_bits(db.ge) / n_low, le=_bits(db.le) / n_high)


def check_requirements(key: str, mode: str, values: tuple[Any, ...], n_low: int, n_high: int) -> tuple[Any, ...]:
    """``values`` checked against :func:`requirement_rule` (ConfigError naming ``key``, one line)."""
    try:
        return requirement_rule(mode, n_low, n_high).check(key, values, tuple[float, ...])
    except ConfigError as e:
        if mode == "snr":
            raise
        db = rule_of(Scenario, "gamma_db")
        fleets = f"N = {n_low}" if n_low == n_high else f"N = {n_low} .. {n_high}"
        raise ConfigError(
            f"{e} for {fleets} UAVs: the SNR 2^(r N) - 1 of N own channels must lie within "
            f"scenario.gamma_db's {db.ge:g} .. {db.le:g} dB"
        ) from None


def _numbers(name: str, values: tuple[Any, ...]) -> tuple[Any, ...]:
    """A list of ``plan.<name>`` values (each already checked against its field's range): non-empty,
    each value once, sorted."""
    if not values:
        raise ConfigError(f"plan.{name}=[]: allowed a non-empty list")
    out = tuple(values)
    check_once(f"plan.{name}", map(str, out))
    return tuple(sorted(out))


@dataclass(frozen=True)
class PlanSettings(Settings):
    """``plan.*``: the grid of cells, the T_max caps and the families the planner compares."""

    section = "plan"

    name: str = setting("default", doc="the preset's name")
    dir: str = setting("runs/plan", doc="folder of the cells' runs and the assembled PLAN.md, plan.json, figures")
    uavs: tuple[int, ...] = setting(
        default_factory=lambda: (1, 2, 3, 4, 5, 6, 7, 8), doc="N, the fleet sizes", ge=1, le=MAX_UAVS, integer=True
    )
    requirement: str = setting(
        "snr",
        choices=MODES,
        doc="snr: requirements are SNR thresholds gamma in dB | rate: rates r in bit/s/Hz "
        "of the whole band, gamma_K = 2^(r K) - 1 over the K channels in use",
    )
    requirements: tuple[float, ...] = setting(
        default_factory=lambda: (0.1, 3.0, 6.0, 10.0), doc="the service levels (dB or bit/s/Hz, per plan.requirement)"
    )
    channels: tuple[int, ...] = setting(
        default_factory=lambda: (0, 1),
        doc="channel counts K: 0 every UAV its own, K >= 1 UAV i on channel i mod K",
        ge=0,
        le=MAX_UAVS,
        integer=True,
    )
    rho: tuple[float, ...] = setting(default_factory=lambda: (4000.0,), doc="cell radii", **same_range(Scenario, "rho"))
    H: tuple[float, ...] = setting(default_factory=lambda: (100.0,), doc="altitudes", **same_range(Scenario, "H"))
    caps: tuple[float, ...] = setting(
        default_factory=lambda: (0.0, 10.0, 30.0, 100.0, 300.0),
        doc="worst-T_max caps the least power is found for",
        unit="s",
        ge=0.0,
    )
    families: tuple[str, ...] = setting(
        default_factory=tuple,
        doc="trajectory families ([]: every registered one with a fixed set of parameters of its own, "
        "and rings: two concentric rings of curve=formation at their own speeds, N >= 2)",
    )
    search_tau: bool = setting(
        True, doc="search the flight period tau with each family's own parameters (P1/P2 as eqs. 12 and 15 state them)"
    )
    families_up_to: int | None = setting(
        None,
        optional=True,
        ge=0,
        le=MAX_UAVS,
        integer=True,
        doc="the largest N whose cells the families' dense fronts are computed "
        "for (null: every N); the cells above are answered by the rings and, on own "
        "channels with an SNR requirement, certified formations (without the rings they need both)",
    )
    assignments: str = setting(
        "roundrobin",
        choices=ASSIGNMENTS,
        doc="roundrobin: UAV i on channel i mod K | all: every partition of the N UAVs into "
        "K channels is a design (N <= 7), the least power over them answers | proximity: "
        "the K channels given out anew at every sample (scenario.assignment=proximity)",
    )

    def check(self) -> None:
        from uavrl.core.errors import check_choice
        from uavrl.physics import CURVES

        for name in ("uavs", "channels", "rho", "H", "caps"):
            object.__setattr__(self, name, _numbers(name, getattr(self, name)))
        reqs = check_requirements(
            "plan.requirements", self.requirement, tuple(self.requirements), self.uavs[0], self.uavs[-1]
        )
        object.__setattr__(self, "requirements", _numbers("requirements", reqs))
        plannable = (*(f for f, cls in CURVES.items() if cls.own_names), RINGS)
        fams = tuple(self.families) or tuple(f for f in plannable if f == RINGS or CURVES[f].plan_default)
        for f in fams:
            if f in CURVES and f not in plannable:
                raise ConfigError(
                    f"plan.families: curve={f} builds its parameters per fleet (scenario.N), and the "
                    f"planner's dense front grids a family's own few: allowed {', '.join(plannable)}"
                )
            check_choice("plan.families", f, plannable)
        check_once("plan.families", fams)
        object.__setattr__(self, "families", fams)
        if self.assignments == "all" and self.uavs[-1] > MAX_ENUMERATED:
            raise ConfigError(
                f"plan.assignments=all enumerates the channel partitions of fleets up to "
                f"{MAX_ENUMERATED} UAVs; plan.uavs={list(self.uavs)}: allowed N <= {MAX_ENUMERATED}"
            )
        above = [n for n in self.uavs if self.families_up_to is not None and n > self.families_up_to]
        if above and RINGS not in fams and (self.requirement != "snr" or self.channels != (0,)):
            raise ConfigError(
                f"plan.families_up_to={self.families_up_to}: cells of N = {above[0]} .. {above[-1]} are "
                "answered by formations alone (plan.families has no rings), which need plan.channels=[0] and "
                f"plan.requirement=snr (this plan: plan.channels={list(self.channels)}, plan.requirement="
                f"{self.requirement}): allowed {self.uavs[-1]} .. {MAX_UAVS} or null here, or the rings among "
                "plan.families"
            )
        unused = [k for k in self.channels if k > self.uavs[-1]]
        if unused:
            raise ConfigError(
                f"plan.channels={list(self.channels)}: K={unused[0]} channels exceed every fleet of "
                f"plan.uavs={list(self.uavs)} (at most as many channels as UAVs)"
            )


@dataclass(frozen=True)
class CellSettings(Settings):
    """``cell.*``: one scenario of the plan's grid (set by the planner's sweeps)."""

    section = "cell"

    N: int = setting(5, doc="number of UAVs", ge=1, le=MAX_UAVS, integer=True)
    mode: str = setting("snr", choices=MODES, doc="what requirement means: snr (dB) | rate (bit/s/Hz of the band)")
    requirement: float = setting(0.1, doc="the SNR threshold in dB (mode snr) or the rate in bit/s/Hz (mode rate)")
    channels: int = setting(
        0, doc="K: 0 every UAV its own channel; K >= 1 UAV i on channel i mod K", ge=0, le=MAX_UAVS, integer=True
    )
    rho: float = setting(4000.0, doc="cell radius", **same_range(Scenario, "rho"))
    H: float = setting(100.0, doc="UAV altitude", **same_range(Scenario, "H"))
    assignment: str = setting(
        "",
        doc="'': UAV i on channel i mod K | N digits, a partition into K channels in "
        "restricted-growth form (first 0, each new channel the next label), e.g. 00111 "
        "| proximity: the K channels given out anew at every sample",
    )

    def check(self) -> None:
        a = self.assignment
        if (
            a
            and a != PROXIMITY
            and not (
                len(a) == self.N
                and a.isdigit()
                and a[0] == "0"
                and all(int(c) <= max(map(int, a[:i])) + 1 for i, c in enumerate(a) if i)
                and len(set(a)) == self.channels
            )
        ):
            raise ConfigError(
                f"cell.assignment={a!r}: allowed '', {PROXIMITY} or {self.N} digits naming a partition into "
                f"cell.channels={self.channels} channels in restricted-growth form (first 0, each new "
                "channel the next label), e.g. "
                + "".join(str(min(i, max(self.channels - 1, 0))) for i in range(self.N))
            )
        if self.channels > self.N:
            raise ConfigError(
                f"cell.channels={self.channels} with cell.N={self.N}: allowed 0 (each UAV its own "
                f"channel) or 1 .. {self.N} channels (at most as many channels as UAVs)"
            )
        check_requirements("cell.requirement", self.mode, (self.requirement,), self.N, self.N)

    @property
    def label(self) -> str:
        """How reports and errors name the cell."""
        unit = "dB" if self.mode == "snr" else "bit/s/Hz"
        k = "own channels" if self.channels == 0 else f"{self.channels} channel(s)"
        if self.assignment:
            k += f" [{self.assignment}]"
        return f"cell N={self.N}, {self.requirement:g} {unit}, {k}, rho={self.rho:g} m, H={self.H:g} m"

    def scenario_values(self) -> dict[str, Any]:
        """The ``scenario.*`` values of this cell: N, rho, H, the channel labels, the threshold mode and
        gamma_db (mode rate: the gamma of K = N channels at rate r, 10 log10(2^(r N) - 1)). Proximity on
        one channel or on N is the static case (one partition) and is set as that."""
        moving = self.assignment == PROXIMITY and 1 < self.channels < self.N
        if self.assignment and self.assignment != PROXIMITY:
            channels = [int(c) for c in self.assignment]
        else:
            channels = None if self.channels in (0, self.N) else [i % self.channels for i in range(self.N)]
        if self.mode == "snr":
            gamma_db = self.requirement
        else:  # within scenario.gamma_db's range (check); clipped to it against rounding at its ends
            db = rule_of(Scenario, "gamma_db")
            gamma_db = 10.0 * math.log10(math.expm1(self.requirement * self.N * math.log(2.0)))
            gamma_db = min(max(gamma_db, db.ge), db.le)
        return {
            "N": self.N,
            "rho": self.rho,
            "H": self.H,
            "gamma_db": gamma_db,
            "threshold": self.mode,
            "channels": channels,
            "assignment": PROXIMITY if moving else "static",
        }


@dataclass(frozen=True)
class PlanConfig(CurveConfig):
    """``conf/plan.yaml``: a cell's job (the groups are validated by their own classes) and the planner."""

    env: Any = None  # the search resolution of the fronts (env.grid_n, env.dt)
    pareto: Any = None
    plan: Any = None
    cell: CellSettings = setting(default_factory=CellSettings, doc="the cell this job plans")
    seed: int = seed_setting()
