"""The typed contract of ``result.json``: what a solver reports, read and written as objects.

:func:`uavrl.reporting.results.solver_result` builds a :class:`SolverResult`; ``to_json()`` gives the
``result.json`` every run writes (the same keys and values as ever: the JSON schema is the
contract with files already on disk, other machines and users' scripts) and
``SolverResult.from_json`` reads one back, so the studies (compare, reproduce, ...) read attributes
instead of string keys. ``from_json(x).to_json() == x`` for every result a run writes
(tests/test_records.py, over the results of every solver kind).

The trace's points are the tracker's own :class:`~uavrl.problems.tracker.TracePoint` (with their JSON
form). Nothing here imports torch: reading results back costs no heavy import.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from uavrl.problems.tracker import TracePoint

__all__ = ["DesignRecord", "LeastTmax", "Resolution", "SolverResult", "TracePoint"]


@dataclass(frozen=True)
class Resolution:
    """A coverage resolution: ``grid_n`` points across the cell's diameter, time step ``dt_s`` (s)."""

    grid_n: int
    dt_s: float

    def to_json(self) -> dict[str, Any]:
        return {"grid_n": self.grid_n, "dt_s": self.dt_s}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Resolution:
        return cls(data["grid_n"], data["dt_s"])


@dataclass(frozen=True)
class DesignRecord:
    """One design evaluated at the report resolution (``best`` and each of ``candidates``).

    ``design``: every parameter by name; ``objective`` (the problem's unit), ``feasible``,
    ``avg_power_w`` (W), ``tmax_worst_s`` (s); ``search_objective``: its objective where the solver
    found it (search resolution; None where it was not searched); ``numbers``: every other number of
    the record, in result.json's order (coverage, the level-flight floor and the gap to it, the
    covering bound, the certificate, the flight envelope, the conventions, the problem's other scores)."""

    design: dict[str, float]
    objective: float
    feasible: bool
    avg_power_w: float
    tmax_worst_s: float
    search_objective: float | None = None
    numbers: dict[str, Any] = field(default_factory=dict)

    _TYPED = ("objective", "feasible", "avg_power_w", "tmax_worst_s", "search_objective")

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = dict(self.design)
        out["avg_power_w"] = self.avg_power_w
        out["tmax_worst_s"] = self.tmax_worst_s
        out.update(self.numbers)
        out["objective"], out["feasible"] = self.objective, self.feasible
        out["search_objective"] = self.search_objective
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any], names: list[str]) -> DesignRecord:
        """A record whose parameters are ``names`` (the result's ``design`` keys; a record written
        without them keeps none)."""
        rest = {k: v for k, v in data.items() if k not in names and k not in cls._TYPED}
        return cls(
            {n: data[n] for n in names if n in data},
            data["objective"],
            data["feasible"],
            data["avg_power_w"],
            data["tmax_worst_s"],
            data.get("search_objective"),
            rest,
        )

    @property
    def flight(self) -> dict[str, Any]:
        """The flight envelope's summary (``{"unavailable": why}`` for a family that gives positions only)."""
        return self.numbers.get("flight") or {}


@dataclass(frozen=True)
class LeastTmax:
    """The design of least worst T_max a search saw (``design``: its parameters), with that T_max
    (s) and its average power (W), at the search resolution."""

    design: dict[str, float]
    tmax_worst_s: float | None
    avg_power_w: float | None
    resolution: str = "search"

    def to_json(self) -> dict[str, Any]:
        return {
            **self.design,
            "tmax_worst_s": self.tmax_worst_s,
            "avg_power_w": self.avg_power_w,
            "resolution": self.resolution,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any], names: list[str]) -> LeastTmax:
        return cls(
            {n: data[n] for n in names if n in data},
            data.get("tmax_worst_s"),
            data.get("avg_power_w"),
            data.get("resolution", "search"),
        )


_KEYS = (
    "kind",
    "solver",
    "problem",
    "curve",
    "seed",
    "objective_unit",
    "feasible",
    "searched",
    "design",
    "best",
    "on_box_edge",
    "box_edge_widenable",
    "candidates",
    "evaluations",
    "validation_evaluations",
    "wall_time_s",
    "trace",
    "search_resolution",
    "report_resolution",
    "flight",
)


@dataclass(frozen=True)
class SolverResult:
    """A solver's ``result.json`` (:mod:`uavrl.reporting.results`): the validated best design and how it was found.

    ``kind``: agent, optimizer, scan (or a study's ground-truth kind); ``problem``: the problem's
    settings (``name``, ``kind``, ``objective_unit``, its cap ``t_th_s`` where it has one);
    ``design`` every parameter of ``best``; ``searched`` the names searched; ``on_box_edge`` and
    ``box_edge_widenable`` by parameter; ``evaluations`` the budget's count and
    ``validation_evaluations`` those at the report resolution; ``wall_time_s`` (s); ``flight`` the
    best's flight envelope; ``least_tmax`` the least worst T_max seen (None when not tracked);
    ``extra``: what one solver or study adds (``budget``, ``library``, ``greedy_final``,
    ``truth_kind``, ``known_from``, ...), as JSON."""

    kind: str
    solver: str
    problem: dict[str, Any]
    curve: str
    seed: int | None
    objective_unit: str
    feasible: bool
    searched: list[str]
    design: dict[str, float]
    best: DesignRecord
    on_box_edge: dict[str, str]
    box_edge_widenable: dict[str, bool]
    candidates: list[DesignRecord]
    evaluations: int
    validation_evaluations: int
    wall_time_s: float
    trace: list[TracePoint]
    search_resolution: Resolution | None
    report_resolution: Resolution | None
    flight: dict[str, Any]
    least_tmax: LeastTmax | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def problem_name(self) -> str:
        return self.problem["name"]

    @property
    def t_th_s(self) -> float | None:
        """The problem's cap on the worst T_max (s), None for a problem without one."""
        return self.problem.get("t_th_s")

    def with_extra(self, **extra: Any) -> SolverResult:
        """This result with ``extra`` keys added (a study's annotations of it)."""
        return replace(self, extra={**self.extra, **extra})

    def to_json(self) -> dict[str, Any]:
        """``result.json`` as written (keys in the order :func:`uavrl.reporting.results.solver_result` gives them)."""
        out: dict[str, Any] = {}
        for k in _KEYS:
            v = getattr(self, k)
            if isinstance(v, (DesignRecord, Resolution)):
                v = v.to_json()
            elif k in ("candidates", "trace"):
                v = [x.to_json() for x in v]
            out[k] = v
        if self.least_tmax is not None:
            out["least_tmax"] = self.least_tmax.to_json()
        out.update(self.extra)
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> SolverResult:
        """A ``result.json`` read back (check it first with :func:`uavrl.reporting.results.result_fault`)."""
        names = list(data["design"])
        kw: dict[str, Any] = {k: data.get(k) for k in _KEYS}
        kw["best"] = DesignRecord.from_json(data["best"], names)
        kw["candidates"] = [DesignRecord.from_json(c, names) for c in data.get("candidates") or []]
        kw["trace"] = [TracePoint.from_json(p) for p in data["trace"]]
        for k in ("search_resolution", "report_resolution"):
            kw[k] = None if data.get(k) is None else Resolution.from_json(data[k])
        for k in ("searched", "on_box_edge", "box_edge_widenable", "flight"):
            kw[k] = kw[k] if kw[k] is not None else ([] if k == "searched" else {})
        least = data.get("least_tmax")
        kw["least_tmax"] = None if least is None else LeastTmax.from_json(least, names)
        known = {f.name for f in fields(cls)}
        kw["extra"] = {k: v for k, v in data.items() if k not in known}
        return cls(**kw)
