"""One full evaluation of designs: average power (W) plus the P_c and T_max maps.

This is the function the CLI (``uavrl.evaluate``), the environment and the search all call.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any

from uavrl.core.errors import ConfigError
from uavrl.core.lazy import lazy_import
from uavrl.physics.bounds import covering_bound, floor_gap
from uavrl.physics.certificate import certify
from uavrl.physics.coverage import (
    CoverageResult,
    CoverageSpec,
    coverage,
    hot_path_threads,
    power_beside_coverage,
    window_lengths,
)
from uavrl.physics.curves.base import Curve, Where, design_prefix
from uavrl.physics.flight import FlightSpec, FlightUnavailable, envelope_summary, flight_envelope
from uavrl.core.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor


@dataclass(frozen=True)
class EnergySpec(Settings):
    """``energy.*``: the family's average-power method (``default``: its first) and the sample step."""

    section = "energy"

    method: str = setting(
        "default", doc="default: the curve's physical method (spiral cycle, oval exact); others: spiral leg, oval eq16"
    )
    dt: float = setting(1.0, doc="time between power samples", unit="s", gt=0.0)


@dataclass
class Evaluation:
    """Results for B designs."""

    curve: Curve
    params: Tensor  # (B, D)
    energy: EnergySpec
    spec: CoverageSpec
    avg_power_w: Tensor  # (B,)
    cov: CoverageResult
    flight: FlightSpec = FlightSpec()
    _envelope: dict[str, Tensor] | None = None
    _numbers: dict[str, list[Any]] | None = None

    def __len__(self) -> int:
        return self.params.shape[0]

    def conventions(self) -> dict[str, Any]:
        """Every modelling choice that produced these numbers."""
        return {
            "curve": self.curve.name,
            **self.curve.describe(),
            "energy_method": self.curve.resolve_method(self.energy.method),
            "energy_dt_s": self.energy.dt,
            "coverage_window": self.spec.window,
            "coverage_horizon_s": self.spec.horizon,
            "coverage_dt_s": self.spec.dt,
            "grid_n": self.spec.grid_n,
            "hole_threshold": self.spec.hole_threshold,
        }

    def envelope(self) -> dict[str, Tensor]:
        """The flight envelope of every design against ``flight.*`` (:func:`~uavrl.physics.flight.flight_envelope`),
        computed on first use (or given, :meth:`given_envelope`)."""
        if self._envelope is None:
            self._envelope = envelope_or_why(self.curve, self.params, self.flight)
        return self._envelope

    def given_envelope(self, env: dict[str, Tensor]) -> None:
        """Use ``env``, these designs' envelope computed with more designs at once
        (:func:`envelope_or_why` of a longer batch, :func:`~uavrl.physics.flight.envelope_rows`)."""
        self._envelope = env

    def flight_summary(self, i: int) -> dict[str, Any]:
        """Design ``i``'s flight envelope as JSON-ready numbers (:func:`~uavrl.physics.flight.envelope_summary`),
        or ``{"unavailable": why}`` for a family that gives positions only."""
        env = self.envelope()
        if "unavailable" in env:
            return {"unavailable": env["unavailable"]}
        return envelope_summary(env, i, self.flight)

    def flight_feasible(self) -> Tensor:
        """(B,) bool: designs the flight limits allow: every one unless ``flight.enforce``, then those
        that stay within them throughout a period."""
        if not self.flight.enforce:
            return torch.ones(len(self), dtype=torch.bool)
        return self.envelope()["within"].clone()

    def design(self, i: int) -> dict[str, float]:
        """Design ``i`` as ``{parameter name: value}``."""
        return {n: float(self.params[i, j]) for j, n in enumerate(self.curve.param_names)}

    def summary(self, i: int) -> dict[str, Any]:
        """The JSON-ready summary of design ``i``: its numbers, their gap to the level-flight floor
        (``gap_to_floor_w``, ``gap_to_floor_pct``), the static covering bound of the scenario
        (:func:`uavrl.physics.bounds.covering_bound`), its grid-free certificate of T_max = 0 where one
        applies (``cover_certificate``, :meth:`certificate`) and its flight envelope against ``flight.*``
        (``flight``: :func:`uavrl.physics.flight.envelope_summary`)."""
        s = self.curve.scenario
        num = self.numbers()
        return {
            **{n: num[n][i] for n in self.curve.param_names},
            "avg_power_w": num["avg_power_w"][i],
            "tmax_worst_s": num["tmax_worst_s"][i],
            "coverage_min": num["coverage_min"][i],
            "coverage_mean": num["coverage_mean"][i],
            "hole_fraction": num["hole_fraction"][i],
            "coverage_radius_m": s.coverage_radius,
            "grid_points": int(self.cov.points.shape[0]),
            "level_flight_min_power_w": s.level_flight_min_power,
            **floor_gap(num["avg_power_w"][i], s),
            "below_level_flight_floor": num["below_level_flight_floor"][i],
            "covering_bound": covering_bound(s),
            "cover_certificate": self.certificate(i),
            "flight": self.flight_summary(i),
            "conventions": self.conventions(),
        }

    def numbers(self) -> dict[str, list[Any]]:
        """Every design's parameters and summary numbers as Python lists, each reduction over the
        batch's maps taken once (what :meth:`summary` reads; a batch's rows cost no pass per row)."""
        if self._numbers is None:
            cov = self.cov
            self._numbers = {
                **{n: self.params[:, j].tolist() for j, n in enumerate(self.curve.param_names)},
                "avg_power_w": self.avg_power_w.to(torch.float64).tolist(),
                "tmax_worst_s": cov.tmax_worst.to(torch.float64).tolist(),
                "coverage_min": cov.coverage_min.to(torch.float64).tolist(),
                "coverage_mean": cov.coverage_mean.to(torch.float64).tolist(),
                "hole_fraction": cov.hole_fraction.tolist(),
                "below_level_flight_floor": self.below_floor().tolist(),
            }
        return self._numbers

    def certificate(self, i: int) -> dict[str, Any] | None:
        """Design ``i``'s grid-free certificate of worst T_max = 0 over the continuum cell
        (:func:`uavrl.physics.certificate.certify`: UAVs circling the centre on own channels), or None
        where none applies."""
        cert = certify(self.curve, self.params[i : i + 1])
        return None if cert is None else cert.to_json()

    def below_floor(self) -> Tensor:
        """(B,) bool: designs whose average power is below the level-flight floor (an open reading)."""
        return below_floor(self.avg_power_w, self.curve.scenario.level_flight_min_power)

    def check_reportable(self, where: Where = "", floor: bool = True) -> None:
        """Raise ConfigError for the first design whose numbers are not finite or not physically
        possible (:func:`unreportable`); ``floor=False`` lets powers below the level-flight floor pass
        (``uavrl.evaluate`` flags them instead: ``below_level_flight_floor``)."""
        floor_w = self.curve.scenario.level_flight_min_power if floor else -math.inf
        bad = unreportable(
            self.avg_power_w,
            self.cov.pc,
            self.cov.tmax,
            window_lengths(self.curve, self.spec, self.params)[:, None],
            floor_w,
        )
        if bad.any():
            i = int(torch.nonzero(bad)[0])
            design = ", ".join(f"{k}={v:g}" for k, v in self.design(i).items())
            p = float(self.avg_power_w[i])
            if floor and math.isfinite(p) and below_floor(self.avg_power_w[i : i + 1], floor_w).item():
                raise ConfigError(
                    f"{design_prefix(where, i, len(self))}design {design}: average power {p:g} W is below "
                    f"the level-flight floor {floor_w:.2f} W, which no closed flight can average: "
                    f"energy.method={self.energy.method} is not a reading a result may report "
                    "(docs/conventions.md)"
                )
            lost = " and UAV positions that are not finite" if torch.isnan(self.cov.pc[i]).any() else ""
            raise ConfigError(
                f"{design_prefix(where, i, len(self))}design {design}: the physics gives no "
                f"finite, physical result (average power {p:g} W{lost}); such a design is outside "
                "the model's numerical range"
            )


def envelope_or_why(curve: Curve, params: Tensor, flight: FlightSpec) -> dict[str, Tensor]:
    """:func:`~uavrl.physics.flight.flight_envelope` of ``params``, or ``{"unavailable": why}`` for a
    family that gives positions only."""
    try:
        return flight_envelope(curve, params, flight)
    except FlightUnavailable as e:
        return {"unavailable": str(e)}  # type: ignore[dict-item]


FLOOR_RTOL = 1e-12
"""Relative slack of the level-flight floor and of the window (the sampled means' rounding)."""


def below_floor(power_w: Tensor, floor_w: float) -> Tensor:
    """(B,) bool: finite average powers (W) below the level-flight floor ``floor_w`` (W)."""
    return torch.isfinite(power_w) & (power_w < floor_w * (1 - FLOOR_RTOL))


def impossible(power_w: Tensor, tmax_s: Tensor, window_s: float | Tensor, floor_w: float) -> Tensor:
    """(B,) bool: the one physics check of every number a result or a ranking holds: an average power
    (W) that is not finite or is below the level-flight floor ``floor_w`` (W), or a T_max (s; (B, ...))
    outside [0, ``window_s``] (s: one, or (B, 1) per design). Every result writer and every ranking asks this."""
    bad = bad_power(power_w) | below_floor(power_w, floor_w)
    t = tmax_s.reshape(len(power_w), -1)
    return bad | ~((t >= 0) & (t <= window_s * (1 + FLOOR_RTOL))).all(-1)


def unreportable(power: Tensor, pc: Tensor, tmax: Tensor, window_s: float | Tensor, floor_w: float) -> Tensor:
    """(B,) bool: :func:`impossible` designs, and those whose maps (or fractions) hold values outside
    P_c in [0, 1]."""
    return impossible(power, tmax, window_s, floor_w) | ~((pc >= 0) & (pc <= 1)).reshape(len(power), -1).all(-1)


def bad_power(power: Tensor) -> Tensor:
    """(B,) bool: average powers that cannot be reported at all (not finite)."""
    return ~torch.isfinite(power)


def record_fault(record: dict[str, Any], window_s: float, floor_w: float) -> str | None:
    """Why one evaluated design of a ``result.json`` (its ``best``, a candidate) cannot be reported or
    ranked (None when it can): the same check as :func:`unreportable`, on its summary numbers."""
    keys = ("avg_power_w", "tmax_worst_s", "coverage_min", "coverage_mean", "hole_fraction")
    for k in keys:
        v = record.get(k) if isinstance(record, dict) else None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return f"{k} is {v!r}, not a number"
    one = {k: torch.tensor([float(record[k])], dtype=torch.float64) for k in keys}
    fine_power, fine_tmax = torch.tensor([abs(floor_w) + 1.0]), torch.zeros(1)  # a reading that passes
    tests = {
        "avg_power_w": (
            lambda t: impossible(t, fine_tmax, window_s, floor_w),
            f"a finite power >= the level-flight floor {floor_w:.2f} W",
        ),
        "tmax_worst_s": (lambda t: impossible(fine_power, t, window_s, floor_w), f"a T_max in [0, {window_s:g}] s"),
    }
    for k in keys:
        test, allowed = tests.get(k, (lambda t: unreportable(fine_power, t, fine_tmax, window_s, floor_w), "[0, 1]"))
        if test(one[k]).item():
            return f"{k}={record[k]!r} is not physical: allowed {allowed}"
    return None


def evaluate_designs(
    curve: Curve,
    params: Tensor,
    energy: EnergySpec = EnergySpec(),
    spec: CoverageSpec = CoverageSpec(),
    device: str | torch.device = "cpu",
    flight: FlightSpec = FlightSpec(),
) -> Evaluation:
    """Average power (over each design's own period) and coverage maps (over the window of
    ``spec``) for each row of ``params`` (B, D; a design without tau gets Table 1's) in one batched pass.
    The flight envelope against ``flight`` is computed when asked for (:meth:`Evaluation.envelope`;
    at once when ``flight.enforce``, so a problem's feasibility can read it).

    Runs under the hot path's thread policy (:mod:`uavrl.physics.threads`): torch on one thread
    for ops of this size, the kernel on the free cores."""
    params = curve.complete(params).reshape(-1, curve.dim)
    curve.check_params(params)
    with hot_path_threads(curve, params.shape[0], spec, device, params):
        power, cov = _power_and_coverage(curve, params, energy, spec, device)
    ev = Evaluation(curve, params, energy, spec, power, cov, flight)
    if flight.enforce:
        ev.envelope()
    return ev


@cache
def _power_pool(pid: int) -> ThreadPoolExecutor:
    """One thread per process for the power beside the coverage path (``pid``: a forked child
    must not use its parent's dead thread)."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="uavrl-power")


def _power_and_coverage(
    curve: Curve, params: Tensor, energy: EnergySpec, spec: CoverageSpec, device: str | torch.device
) -> tuple[Tensor, CoverageResult]:
    """Average power (W, on the CPU) and coverage maps of ``params``: one after the other, or the
    power on a second thread while the coverage path runs where the cores are free
    (:func:`uavrl.physics.coverage.power_beside_coverage`). The same numbers either way; the
    energy step is checked first, and a failing power reports its own error as it would first."""
    if not power_beside_coverage(curve, params, spec, energy.dt, energy.method, device):
        return curve.average_power(params.to(device), energy.method, energy.dt).cpu(), coverage(
            curve, params, spec, device
        )
    curve.check_energy_dt(energy.method, energy.dt, params)
    future = _power_pool(os.getpid()).submit(curve.average_power, params.to(device), energy.method, energy.dt)
    try:
        cov = coverage(curve, params, spec, device)
    except Exception:
        first = future.exception()
        if first is not None:
            raise first from None
        raise
    return future.result().cpu(), cov
