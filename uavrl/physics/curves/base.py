"""What every trajectory family shares: N UAVs on one closed path, polar kinematics, a declared design space.

A family is one subclass of :class:`Curve` (registered with :func:`uavrl.physics.curves.register_curve`)
plus one YAML file in ``conf/curve/``. The class declares

* ``params``: its own design parameters (:class:`Param`: name, unit, default design, search box,
  allowed range), any number of them. The base class appends the flight period ``tau`` (:data:`TAU`,
  s) to every family, so designs are tensors of shape (B, D) with D = ``len(params)`` and ``tau`` in
  the last column; a family reads it per design with :meth:`Curve.tau_of` (it may declare its own
  ``Param("tau", ...)`` for another default or box, still placed last);
* ``options``: its convention options, each a tuple of allowed values, the first the default;
* ``energy_methods``: the average-power methods it offers, the first the default; ``open_methods``
  those of them that are no closed flight's average (readings for the audit, refused for search);

and implements the schedule (:meth:`Curve.offsets`, per design; :meth:`Curve.period`, tau by default)
and one UAV's polar state in its local time (:meth:`Curve.local_polar`). It may override :meth:`Curve.project` /
:meth:`Curve.feasible` (a feasible set inside the box, e.g. a <= b), :meth:`Curve.check_design`
(cross-parameter rules) and :meth:`Curve.average_power` (its own energy methods). Every caller
(energy, config, environment, scan, optimisers, plots, reports) asks the curve; nothing branches on
its name.

Shapes: ``params`` (B, D); ``t`` (T,) in s; positions (B, N, T, 2) in m. A design of the family's own
parameters only (B, D - 1) is completed with Table 1's tau (:meth:`Curve.complete`).
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from uavrl.core.lazy import lazy_import
import uavrl.core.stop as stop
from uavrl.core.errors import ConfigError, check_choice, check_range, show
from uavrl.physics.energy import power_eq8
from uavrl.physics.kinematics import Kinematics
from uavrl.physics.scenario import Scenario

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor


@dataclass(frozen=True)
class Param:
    """One design parameter of a family.

    ``low``/``high`` bound what the physics accepts (``None``: unbounded); ``high`` may name a
    scenario attribute (``"rho"``) for a bound that depends on the cell. ``box`` is the default
    search box of the solvers (``curve.box.<name>``), ``default`` the default design (``curve.<name>``).
    """

    name: str
    default: float
    box: tuple[float, float]
    unit: str = ""
    low: float | None = None
    low_open: bool = False
    high: float | str | None = None
    high_open: bool = False
    doc: str = ""
    group: str = ""
    """The config group it is read from (``curve.<group>``, a list; box ``curve.box.<group>``): a
    per-UAV schedule group (``T``, ``theta``) or one of the family's :attr:`Curve.groups`; "" for
    a parameter of its own key (``curve.<name>``)."""
    index: int = 0
    """Its position in the group's list."""


def range_words(
    low: float | None, low_open: bool, high: float | None, high_open: bool, high_attr: str | None, unit: str
) -> str:
    """An allowed range in words, e.g. ``>= 0 and <= scenario.rho = 4000 (m)`` (``high_attr``: the
    scenario attribute the upper bound is, None for a number)."""
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        name = f"scenario.{high_attr} = {high:g}" if high_attr else f"{high:g}"
        parts.append(f"{'<' if high_open else '<='} {name}")
    text = " and ".join(parts) or "any finite value"
    return f"{text} ({unit})" if unit else text


@dataclass(frozen=True)
class Extra:
    """A family setting that is neither a design parameter nor a convention option: a count or a
    length (``curve.<name>``), checked against [``low``, ``high``] (``high`` may name a scenario
    attribute, e.g. ``"rho"``) and passed to the family's constructor."""

    name: str
    kind: type  # int or float
    default: float
    low: float | None = None
    high: float | str | None = None
    unit: str = ""
    doc: str = ""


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
        """Q = r e;  V = r' e + r psi' e_perp;  A = (r'' - r psi'^2) e + (2 r' psi' + r psi'') e_perp.

        Without derivatives only Q is computed (the coverage path)."""
        pos = polar_to_xy(self.r, self.psi)
        if self.dr is None:
            return Kinematics(pos)
        c, s = torch.cos(self.psi), torch.sin(self.psi)

        def frame(radial: Tensor, tangential: Tensor) -> Tensor:
            return torch.stack((radial * c - tangential * s, radial * s + tangential * c), dim=-1)

        vel = frame(self.dr, self.r * self.dpsi)
        acc = frame(
            self.d2r - self.r * self.dpsi**2,
            2.0 * self.dr * self.dpsi + self.r * self.d2psi,
        )
        return Kinematics(pos, vel, acc)


def polar_to_xy(r: Tensor, psi: Tensor) -> Tensor:
    """(..., 2) positions in m, (r cos psi, r sin psi), written in place into one buffer (the hot
    path's cheapest form: no stacked temporaries)."""
    r, psi = torch.broadcast_tensors(r, psi)
    out = torch.empty((*psi.shape, 2), dtype=psi.dtype, device=psi.device)
    torch.cos(psi, out=out[..., 0])
    torch.sin(psi, out=out[..., 1])
    return out.mul_(r[..., None])


PER_UAV = ("T", "theta")
"""Schedule groups that ``curve.per_uav`` can make per-UAV design parameters: ``T`` adds T1..TN
(each UAV's start offset, s), ``theta`` adds theta1..thetaN (each UAV's rotation, rad)."""


def check_per_uav(groups: Sequence[str], own: Sequence[str] = ()) -> tuple[str, ...]:
    """``curve.per_uav``: a list of distinct groups, the family's own parameters ``own`` (each UAV
    its own value) and :data:`PER_UAV` schedule groups, kept in that order."""
    groups = [str(g) for g in groups]
    allowed = (*own, *PER_UAV)
    for g in groups:
        if g not in allowed:
            raise ConfigError(
                f"curve.per_uav=[{','.join(groups)}]: unknown group {g!r}; allowed a list of "
                f"{', '.join(PER_UAV)} (each UAV's start offset, its rotation)"
                + (f" and {', '.join(own)} (each UAV its own)" if own else "")
            )
        if groups.count(g) > 1:
            raise ConfigError(f"curve.per_uav=[{','.join(groups)}]: {g!r} is listed twice")
    return tuple(g for g in allowed if g in groups)


TAU = Param(
    "tau",
    1000.0,
    box=(100.0, 4000.0),
    unit="s",
    low=0.0,
    low_open=True,
    doc="flight period: one outbound spiral leg / one oval lap (Table 1: 1000 s)",
)
"""The flight period tau of eq. (2)/(4), a design parameter of every family (``curve.tau``)."""


def _first_bad(mask: Tensor) -> int:
    return int(torch.nonzero(mask.reshape(-1))[0].item())


def first_row(mask: Tensor | np.ndarray) -> int:
    """The index of the first True of a (B,) mask, a tensor or a NumPy array (no torch for the latter)."""
    if isinstance(mask, np.ndarray):
        return int(np.flatnonzero(mask.reshape(-1))[0])
    return _first_bad(mask)


Where = str | Callable[[int], str]
"""Where designs come from, for messages: a prefix that may hold ``{row}``, or a function of the row."""


def design_prefix(where: Where, row: int, batch: int) -> str:
    """Location prefix of a message about design ``row``: ``where`` may hold ``{row}`` or map the
    row to a prefix (a CSV line, say); without it, a batch of several designs names the row."""
    if callable(where):
        return where(row)
    if where:
        return where.format(row=row)
    return f"design row {row}: " if batch > 1 else ""


class Curve(ABC):
    """A trajectory family: N UAVs on one closed path with start offsets T_i and phases theta_i."""

    name: ClassVar[str]
    params: tuple[Param, ...]  # the family's declaration; an instance with ``per_uav`` has its own
    options: ClassVar[dict[str, tuple[str, ...]]] = {}
    energy_methods: ClassVar[tuple[str, ...]] = ("exact",)
    open_methods: ClassVar[tuple[str, ...]] = ()
    """Energy methods that are not the average power of a closed flight (they can fall below the
    level-flight floor): evaluated and audited, never searched (:func:`uavrl.configuration.experiment.check_searchable`)."""
    doc: ClassVar[str] = ""

    per_uav_groups: ClassVar[tuple[str, ...]] = PER_UAV
    """The :data:`PER_UAV` schedule groups ``curve.per_uav`` may list for this family (its config
    keys ``curve.T``, ``curve.theta`` and their boxes exist only for these)."""
    groups: ClassVar[tuple[str, ...]] = ()
    """The family's own value groups: config keys ``curve.<group>`` holding a list of parameters
    (those whose :attr:`Param.group` names it; [] for their defaults), each with one search box
    ``curve.box.<group>``, and names ``curve.search`` may use for all of them."""
    extras: ClassVar[tuple[Extra, ...]] = ()
    """The family's settings beyond parameters and options (:class:`Extra`), e.g. a count of terms."""
    plan_default: ClassVar[bool] = True
    """Whether the planner grids the family by default (``plan.families=[]``; a family whose fronts
    repeat another's, as one ring of the formation family repeats the oval's, says False)."""
    rules_on_arrays: ClassVar[bool] = False
    """Whether :meth:`check_design` takes a NumPy array (B, D) too (its rules compare columns, as the
    oval's and the formation's do), so that :meth:`check_values` checks a config's design before torch
    is imported; otherwise its rules wait for :meth:`check_params`."""
    flight_limits: ClassVar[bool] = False
    """Whether the fixed-wing limits bind by default (``flight.enforce: null``): the paper's families
    impose none; a free-form family must keep to them."""

    def __init__(self, scenario: Scenario, per_uav: Sequence[str] = (), **options: float | str) -> None:
        self.scenario = scenario
        extras = {e.name: e for e in self.extras}
        unknown = sorted(set(options) - set(self.options) - set(extras))
        if unknown:
            raise ConfigError(
                f"unknown config key 'curve.{unknown[0]}' for curve={self.name}: "
                f"allowed {', '.join([*self.options, *extras]) or 'no options'}"
            )
        self.choices = {
            k: check_choice(f"curve.{k}", options.get(k, allowed[0]), allowed) for k, allowed in self.options.items()
        }
        self.settings: dict[str, float] = {}
        for name, e in extras.items():
            high = getattr(scenario, e.high) if isinstance(e.high, str) else e.high
            given = options.get(name, e.default)
            value = check_range(f"curve.{name}", given, integer=e.kind is int)  # a number, an integer where due
            if (e.low is not None and value < e.low) or (high is not None and value > high):
                words = range_words(e.low, False, high, False, e.high if isinstance(e.high, str) else None, e.unit)
                raise ConfigError(f"curve.{name}={show(given)} is out of range: allowed {words}")
            self.settings[name] = int(value) if e.kind is int else float(value)
        cls = type(self)
        self.per_uav = check_per_uav(per_uav, cls.own_names if cls.per_uav_groups else ())
        self._family: Curve | None = None  # the family with shared parameters, where UAVs have their own
        if self.per_uav:  # this instance's design space: the family's (per-UAV ones expanded), schedules, tau
            extra = self._schedule_params()
            n = scenario.N
            own: list[Param] = []
            for p in cls.params[: cls.tau_index]:
                if p.name in self.per_uav:
                    own += [
                        dataclasses.replace(
                            p, name=f"{p.name}{i + 1}", group=p.name, index=i, doc=f"{p.doc} (UAV {i + 1})"
                        )
                        for i in range(n)
                    ]
                else:
                    own.append(p)
            self.params = (*own, *extra, cls.params[cls.tau_index])
            self.param_names = tuple(p.name for p in self.params)
            self.own_names = tuple(p.name for p in own)
            self.dim = len(self.params)
            self.tau_index = self.dim - 1
            self._schedule_cols = {
                g: [self.param_names.index(f"{g}{i + 1}") for i in range(n)] for g in self.per_uav if g in PER_UAV
            }
            if any(g in cls.own_names for g in self.per_uav):
                self._own_per_uav(options)

    # ---- each UAV its own family parameters (``curve.per_uav=[k,zeta]``) ------------------------
    def _own_per_uav(self, options: dict[str, float | str]) -> None:
        """Route every family method through a plain instance of the family (shared parameters),
        one UAV at a time: UAV i's design is the family's with its own values (:meth:`uav_rows`)."""
        cls = type(self)
        self._family = cls(self.scenario, **options)
        n = self.scenario.N
        self._family_cols = [
            [self.param_names.index(f"{p.name}{i + 1}") for i in range(n)]
            if p.name in self.per_uav
            else [self.param_names.index(p.name)] * n
            for p in cls.params[: cls.tau_index]
        ]
        # instance attributes shadow the family's own methods, which read the shared layout
        self.average_power = self._uav_average_power  # type: ignore[method-assign]
        self.check_design = self._uav_check_design  # type: ignore[method-assign]
        self.feasible = self._uav_feasible  # type: ignore[method-assign]
        self.project = self._uav_project  # type: ignore[method-assign]

    def uav_rows(self, params: Tensor, i: int) -> Tensor:
        """UAV ``i``'s design (B, family D) in the family's own layout (shared parameters, tau last),
        from designs (B, D) of an instance whose UAVs have their own family parameters."""
        cols = [c[i] for c in self._family_cols] + [self.tau_index]
        return params[:, cols]

    def _uav_average_power(self, params: Tensor, method: str = "default", dt: float = 1.0) -> Tensor:
        """The mean over the N UAVs of each one's average power in W (the family's, at its own values)."""
        assert self._family is not None
        params = self.complete(params).reshape(-1, self.dim)
        return torch.stack(
            [self._family.average_power(self.uav_rows(params, i), method, dt) for i in range(self.scenario.N)]
        ).mean(0)

    def _uav_check_design(self, params: Tensor, where: Where = "") -> None:
        assert self._family is not None
        batch = params.shape[0]
        for i in range(self.scenario.N):
            self._family.check_design(
                self.uav_rows(params, i), lambda r, i=i: f"{design_prefix(where, r, batch)}UAV {i + 1}: "
            )

    def _uav_feasible(self, params: Tensor) -> Tensor:
        assert self._family is not None
        ok = torch.ones(params.shape[:-1], dtype=torch.bool, device=params.device)
        for i in range(self.scenario.N):
            ok &= self._family.feasible(self.uav_rows(params.reshape(-1, self.dim), i)).reshape(ok.shape)
        return ok

    def _uav_project(self, params: Tensor, fixed: frozenset[str] = frozenset()) -> Tensor:
        """The family's projection UAV by UAV (a shared parameter it moves stays moved for the next)."""
        assert self._family is not None
        cls = type(self)
        params = params.reshape(-1, self.dim).clone()
        for i in range(self.scenario.N):
            names = [f"{p.name}{i + 1}" if p.name in self.per_uav else p.name for p in cls.params[: cls.tau_index]]
            own_fixed = frozenset(p.name for p, n in zip(cls.params, names) if n in fixed)
            own_fixed |= frozenset({"tau"} if "tau" in fixed else ())
            moved = self._family.project(self.uav_rows(params, i), own_fixed)
            for j, cols in enumerate(self._family_cols):
                params[:, cols[i]] = moved[:, j]
            params[:, self.tau_index] = moved[:, -1]
        return params

    def _schedule_params(self) -> list[Param]:
        """The per-UAV schedule parameters of :data:`PER_UAV` groups ``self.per_uav``: defaults the
        family's own schedule at its default design, boxes one period (T_i) and one turn (theta_i)."""
        cls = type(self)
        base = torch.tensor([[p.default for p in cls.params]], dtype=torch.float64)
        n = self.scenario.N
        start, phase = (torch.broadcast_to(x, (1, n)) for x in self.offsets(base))
        period = float(self.period(base)[0])
        out = []
        if "T" in self.per_uav:
            out += [
                Param(
                    f"T{i + 1}",
                    float(start[0, i]),
                    box=(0.0, period),
                    unit="s",
                    group="T",
                    index=i,
                    doc=f"start offset of UAV {i + 1} (its local time is t - T{i + 1})",
                )
                for i in range(n)
            ]
        if "theta" in self.per_uav:
            out += [
                Param(
                    f"theta{i + 1}",
                    float(phase[0, i]),
                    box=(0.0, 2.0 * math.pi),
                    unit="rad",
                    group="theta",
                    index=i,
                    doc=f"rotation of UAV {i + 1}'s path about the cell centre",
                )
                for i in range(n)
            ]
        return out

    def __getattr__(self, key: str) -> str | float:
        # the chosen conventions and settings read as attributes: ``spiral.wrap``, ``fourier.harmonics``
        for table in ("choices", "settings"):
            values = self.__dict__.get(table, {})
            if key in values:
                return values[key]
        raise AttributeError(key)

    def group_members(self) -> dict[str, list[int]]:
        """Group name -> the columns of its parameters in list order, for the per-UAV schedule groups
        in ``per_uav`` and the family's :attr:`groups`."""
        out: dict[str, list[int]] = {}
        for j, p in enumerate(self.params):
            if p.group:
                out.setdefault(p.group, []).append(j)
        for cols in out.values():
            cols.sort(key=lambda j: self.params[j].index)
        return out

    param_names: tuple[str, ...] = ()
    """The parameters' names, in order, ``tau`` last (set from ``params``)."""
    own_names: ClassVar[tuple[str, ...]] = ()
    """The family's own parameters (all but ``tau``): what a solver searches by default (``curve.search``)."""
    dim: int = 0
    """D, the number of design parameters, ``tau`` included (set from ``params``)."""
    tau_index: int = -1
    """Column of ``tau`` in a design (the last)."""

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if "params" in cls.__dict__:
            own = tuple(p for p in cls.params if p.name != "tau")
            tau = next((p for p in cls.params if p.name == "tau"), TAU)
            cls.params = (*own, tau)
            cls.param_names = tuple(p.name for p in cls.params)
            cls.own_names = tuple(p.name for p in own)
            cls.dim = len(cls.params)
            cls.tau_index = cls.dim - 1

    def tau_of(self, params: Tensor) -> Tensor:
        """The flight period tau in s of each design (``params[..., tau]``), shape ``params.shape[:-1]``."""
        return params[..., self.tau_index]

    def complete(self, params: Tensor) -> Tensor:
        """Designs (B, D) in float64: a design of the family's own parameters only (B, D - 1) gets
        the default tau (:data:`TAU`, Table 1) appended; any other width is a ConfigError."""
        params = torch.as_tensor(params, dtype=torch.float64)
        if params.shape[-1:] == (self.dim,):
            return params
        if params.shape[-1:] == (self.dim - 1,):
            tau = self.params[self.tau_index].default
            return torch.cat((params, torch.full_like(params[..., :1], tau)), -1)
        raise ConfigError(
            f"curve={self.name}: a design has {self.dim} parameters ({', '.join(self.param_names)}), "
            f"or {self.dim - 1} without tau; got {params.shape[-1] if params.dim() else 0}"
        )

    # ---- the design space ------------------------------------------------------------------
    def default_design(self) -> Tensor:
        """(1, D): every parameter's default."""
        return torch.tensor([[p.default for p in self.params]], dtype=torch.float64)

    def limits(self) -> list[tuple[float | None, bool, float | None, bool]]:
        """Per parameter (low, low_open, high, high_open), scenario-dependent bounds resolved."""
        out = []
        for p in self.params:
            high = getattr(self.scenario, p.high) if isinstance(p.high, str) else p.high
            out.append((p.low, p.low_open, high, p.high_open))
        return out

    def describe_limit(self, i: int) -> str:
        """The allowed range of parameter ``i`` in words, e.g. ``>= 0 and <= scenario.rho = 4000 (m)``."""
        p = self.params[i]
        return range_words(*self.limits()[i], p.high if isinstance(p.high, str) else None, p.unit)

    def check_values(self, rows: Sequence[Sequence[float]], where: Where = "", cross: bool = False) -> None:
        """:meth:`check_params` on a few designs of full width given as Python numbers, without torch:
        a config's design and box are refused before anything imports it (docs/performance.md,
        "Start-up"). The same first parameter, first design and message; ``cross``: then the
        cross-parameter rules, where :attr:`rules_on_arrays` allows (the rest at :meth:`check_params`)."""
        lim = self.limits()

        def ok(x: float, j: int) -> bool:
            lo, lo_open, hi, hi_open = lim[j]
            return (
                math.isfinite(x)
                and (lo is None or (x > lo if lo_open else x >= lo))
                and (hi is None or (x < hi if hi_open else x <= hi))
            )

        for j in range(self.dim):
            for r, row in enumerate(rows):
                if not ok(float(row[j]), j):
                    raise ConfigError(
                        f"{design_prefix(where, r, len(rows))}curve.{self.params[j].name}={float(row[j]):g} "
                        f"is out of range: allowed {self.describe_limit(j)}"
                    )
        if cross and self.rules_on_arrays:
            self.check_design(np.asarray(rows, dtype=np.float64), where)

    def check_params(self, params: Tensor, where: Where = "", cross: bool = True) -> None:
        """Raise ConfigError naming the first parameter out of its allowed range, then (``cross``)
        the first design that breaks a cross-parameter rule (:meth:`check_design`).

        ``where`` prefixes the message and may contain ``{row}`` (the 0-based row index).
        """
        params = self.complete(params).reshape(-1, self.dim)
        batch = params.shape[0]
        low, low_open, high, high_open = self._limit_rows(params.dtype, params.device)  # (D,) each: one pass
        ok = torch.where(low_open, params > low, params >= low) & torch.where(high_open, params < high, params <= high)
        ok &= torch.isfinite(params)
        if not bool(ok.all()):
            j = _first_bad(~ok.all(0))  # the first parameter out of range, then its first design
            col = params[:, j]
            r = _first_bad(~ok[:, j])
            raise ConfigError(
                f"{design_prefix(where, r, batch)}curve.{self.params[j].name}={float(col[r]):g} "
                f"is out of range: allowed {self.describe_limit(j)}"
            )
        if cross:
            self.check_design(params, where)

    def _limit_rows(self, dtype: torch.dtype, device: torch.device) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """:meth:`limits` as tensors (D,): lows (-inf where none), whether open, highs (+inf), whether open."""
        lim = self.limits()
        low = torch.tensor([-math.inf if lo is None else lo for lo, _, _, _ in lim], dtype=dtype, device=device)
        high = torch.tensor([math.inf if hi is None else hi for _, _, hi, _ in lim], dtype=dtype, device=device)
        low_open = torch.tensor([lo is not None and lo_open for lo, lo_open, _, _ in lim], device=device)
        high_open = torch.tensor([hi is not None and hi_open for _, _, hi, hi_open in lim], device=device)
        return low, low_open, high, high_open

    def check_design(self, params: Tensor, where: Where = "") -> None:
        """Cross-parameter rules (none by default); raise ConfigError naming the first bad row."""

    def check_box(self, design: Tensor, box: Tensor, fixed: frozenset[str]) -> None:
        """Refuse (ConfigError, one line naming ``curve.box.<key>`` and a box that fits) a search box
        from which a solver, moving every parameter not in ``fixed`` within ``box`` (2, D) and the
        rest at ``design`` (1, D), reaches a design that :meth:`project` does not bring back into
        the family's feasible set. Nothing to refuse by default: the base and the paper's families
        project every design of their box onto the feasible set (ovals keep a <= b)."""

    def project(self, params: Tensor, fixed: frozenset[str] = frozenset()) -> Tensor:
        """The nearest design of the family's feasible set that keeps the parameters named in
        ``fixed`` (those not searched) as they are (identity by default; ovals keep a <= b)."""
        return params

    def feasible(self, params: Tensor) -> Tensor:
        """(B,) bool: which designs satisfy the cross-parameter rules (all by default)."""
        return torch.ones(params.shape[:-1], dtype=torch.bool, device=params.device)

    # ---- schedule -------------------------------------------------------------------------
    def uav_schedule(self, params: Tensor) -> tuple[Tensor, Tensor]:
        """Start offsets T_i (s) and phases theta_i (rad) of designs ``params`` (B, D), each (B, N):
        the family's :meth:`offsets`, or the design's own columns for the groups in ``per_uav``."""
        shape = (params.shape[0], self.scenario.N)
        start, phase = (torch.broadcast_to(x.to(params.device, params.dtype), shape) for x in self.offsets(params))
        if self.per_uav:
            if "T" in self.per_uav:
                start = params[:, self._schedule_cols["T"]]
            if "theta" in self.per_uav:
                phase = params[:, self._schedule_cols["theta"]]
        return start, phase

    @abstractmethod
    def offsets(self, params: Tensor) -> tuple[Tensor, Tensor]:
        """Start offsets T_i (s) and rotational phases theta_i (rad) of designs ``params`` (B, D),
        each broadcastable to (B, N) (the offsets scale with each design's tau)."""

    def period(self, params: Tensor) -> Tensor:
        """(B,): time in s after which every UAV is back where it was (one closed cycle); tau by default."""
        return self.tau_of(self.complete(params).reshape(-1, self.dim))

    # ---- one UAV in its local time ----------------------------------------------------------
    @abstractmethod
    def local_polar(self, params: Tensor, tl: Tensor, derivatives: bool = False) -> Polar:
        """Polar state of the un-rotated path at local times ``tl`` (broadcast against params (..., D))."""

    # ---- all UAVs --------------------------------------------------------------------------
    def kinematics(self, params: Tensor, t: Tensor, derivatives: bool = False) -> Kinematics:
        """State of all N UAVs at absolute times ``t``: tensors of shape (B, N, T, 2); velocities
        and accelerations only with ``derivatives`` (energy, flight limits)."""
        params = self.complete(params).reshape(-1, self.dim).to(device=t.device, dtype=t.dtype)
        T_i, theta_i = self.uav_schedule(params)
        tl = t[None, None, :] - T_i[:, :, None]  # (B, N, T)
        if self._family is not None:  # each UAV its own family parameters: (B, N, 1, family D)
            rows = torch.stack([self.uav_rows(params, i) for i in range(self.scenario.N)], 1)
            polar = self._family.local_polar(rows[:, :, None, :], tl, derivatives)
        else:
            polar = self.local_polar(params[:, None, None, :], tl, derivatives)  # -> (B, N, T)
        polar.psi = polar.psi + theta_i[:, :, None]
        return polar.to_cartesian()

    def uav_kinematics(
        self, params: Tensor, uav: Tensor, t: Tensor, schedule: tuple[Tensor, Tensor] | None = None
    ) -> Kinematics:
        """State of one UAV per sample: UAV ``uav[s]`` (S,) of design ``params[s]`` (S, D) at absolute
        time ``t[s]`` (S,) s, with velocity and acceleration, each (S, 2); ``schedule``: that UAV's
        start offset and rotation per sample, (S,) each, where known (:meth:`uav_schedule`). Element
        by element the same arithmetic as :meth:`kinematics` (the flight envelope reads single
        samples with it)."""
        pick = uav[:, None]
        if schedule is None:
            T_i, theta_i = self.uav_schedule(params)
            schedule = T_i.gather(1, pick)[:, 0], theta_i.gather(1, pick)[:, 0]
        tl = t - schedule[0]
        if self._family is not None:  # each UAV its own family parameters
            rows = torch.stack([self.uav_rows(params, i) for i in range(self.scenario.N)], 1)
            rows = rows.gather(1, pick[:, :, None].expand(-1, 1, rows.shape[-1]))[:, 0]
            polar = self._family.local_polar(rows, tl, True)
        else:
            polar = self.local_polar(params, tl, True)
        polar.psi = polar.psi + schedule[1]
        return polar.to_cartesian()

    def flight_corners(self, params: Tensor) -> Tensor | None:
        """(B, C): local times in [0, period) (s) of the joins between the pieces on which one UAV's
        motion is smooth (a corner, a U-turn, a jump may sit there; nowhere else), or None where the
        family does not know them (the flight envelope then reads every sample,
        :func:`uavrl.physics.flight.sampled_envelope`). The default: None."""
        return None

    def tau_within_limits(
        self, params: Tensor, v_min: float, v_max: float, load_max: float
    ) -> tuple[float, float] | None:
        """The periods tau (s) at which one design (1, D), its other parameters kept, flies within the
        speed limits [``v_min``, ``v_max``] (m/s) and the load factor ``load_max``: (lo, hi), empty
        where lo > hi; None where the family has no closed form for it (the default)."""
        return None

    flight_knots: int = 16
    """Samples at which the flight envelope first reads each smooth stretch of a UAV's motion
    (:func:`uavrl.physics.flight.flight_envelope`): its speed, load factor and radius have at most
    one extremum between two neighbouring ones (docs/physics.md)."""

    def positions(self, params: Tensor, t: Tensor) -> Tensor:
        """Positions in m of all N UAVs at times ``t`` (s): shape (B, N, T, 2).

        The coverage path: :meth:`local_polar` is asked for no derivatives, so a family gets a
        positions-only path from its declaration alone (identical to ``kinematics(...,
        derivatives=True).pos``; tests/test_trajectories.py checks every family and convention)."""
        return self.kinematics(params, t).pos

    def describe(self) -> dict[str, str]:
        """The conventions and settings this curve was built with (for reports); ``per_uav`` where set."""
        return {
            **self.choices,
            **{k: f"{v:g}" for k, v in self.settings.items()},
            **({"per_uav": ",".join(self.per_uav)} if self.per_uav else {}),
        }

    # ---- energy ----------------------------------------------------------------------------
    def resolve_method(self, method: str) -> str:
        """Map ``default`` to the family's first method and check the choice."""
        if method == "default":
            return self.energy_methods[0]
        return check_choice(f"energy.method (curve={self.name})", method, ("default", *self.energy_methods))

    def energy_span(self, method: str, params: Tensor) -> Tensor:
        """(B,): length in s of the stretch of flight the method samples for each design
        (``energy.dt`` may not exceed it): one period by default."""
        return self.period(params)

    def check_energy_dt(self, method: str, dt: float, params: Tensor) -> None:
        """``energy.dt`` must be positive and no longer than the shortest sampled span of ``params``."""
        span = float(self.energy_span(self.resolve_method(method), self.complete(params).reshape(-1, self.dim)).min())
        check_range("energy.dt", dt, low=0.0, low_open=True, high=span)

    def energy_rows(self, params: Tensor, method: str, dt: float) -> tuple[str, Tensor]:
        """The energy ``method`` resolved (``default``: the family's) and ``params`` as complete (B, D)
        rows, with ``energy.dt`` (s) checked against their shortest sampled span: what every
        :meth:`average_power` starts from."""
        method = self.resolve_method(method)
        params = self.complete(params).reshape(-1, self.dim)
        self.check_energy_dt(method, dt, params)
        return method, params

    def average_power(self, params: Tensor, method: str = "default", dt: float = 1.0) -> Tensor:
        """Average propulsion power in W of one UAV for each design row of ``params`` (B, D),
        over the design's own period.

        All UAVs fly the same path shifted in time and rotated, so one UAV's average is everyone's.
        The base class offers ``exact``: eq. (8) from the exact derivatives at the midpoints of
        ``dt``-long steps over one period.
        """
        method, params = self.energy_rows(params, method, dt)
        return self._exact_power(params, dt)

    smooth_pieces: ClassVar[int] = 1
    """The period splits into this many equal pieces on which the motion is smooth (ovals: the four
    quarters, joined by kinks): the ``exact`` power is sampled piece by piece, never across a join."""

    def _exact_power(self, params: Tensor, dt: float) -> Tensor:
        pieces = self.smooth_pieces

        def power(rows: Tensor, local: Tensor, piece: Tensor) -> Tensor:
            t = torch.cat([k * piece + local for k in range(pieces)], -1)  # (G, pieces n)
            kin = self.local_polar(rows[:, None, :], t, derivatives=True).to_cartesian()
            return power_eq8(kin, self.scenario)

        return sampled_mean(params, self.period(params) / pieces, dt, True, power)


def step_groups(lengths: Tensor, dt: float) -> dict[int, Tensor]:
    """Rows of ``lengths`` (B,) (s) grouped by their step count ``n = ceil(length/dt)`` (at least 1)."""
    groups: dict[int, list[int]] = {}
    for i, length in enumerate(lengths.tolist()):
        groups.setdefault(max(1, int(math.ceil(length / dt - 1e-9))), []).append(i)
    return {n: torch.tensor(rows, dtype=torch.long, device=lengths.device) for n, rows in groups.items()}


def sample_steps(length: Tensor, n: int, midpoint: bool, first: int = 0, end: int | None = None) -> Tensor:
    """(G, end - first) sample times in s covering ``[0, length]`` of each row of ``length`` (G, 1)
    with ``n`` equal steps of ``h = length/n``: their midpoints ``(j + 1/2) h`` or ends ``(j + 1) h``,
    for steps j = ``first`` .. ``end`` - 1 (default: all n). (A ``dt`` that does not divide the
    length neither drops the remainder nor overshoots it.)"""
    h = length / n
    j = torch.arange(first, n if end is None else end, dtype=length.dtype, device=length.device)
    return (j + 0.5) * h if midpoint else (j + 1.0) * h


ENERGY_PASS = 1 << 18
"""Samples (designs x times) per pass of :func:`sampled_mean`: designs are taken together up to it,
and one design's longer span is summed in slices of it, with a stop check (:mod:`uavrl.core.stop`)
between the passes (measured: 2^20 spiral samples with their derivatives take 0.75-1.2 s on one
thread at a load of 4 on 2 cores, so a pass takes about 0.2-0.3 s)."""


def sampled_mean(
    params: Tensor, lengths: Tensor, dt: float, midpoint: bool, power: Callable[[Tensor, Tensor, Tensor], Tensor]
) -> Tensor:
    """(B,): the mean over its samples of ``power(rows, t, length)`` for each design of ``params``
    (B, D), sampled with ``n = ceil(length/dt)`` equal steps over its own ``lengths`` (B,) (s; see
    :func:`sample_steps`). Designs are grouped by ``n``, so each is sampled exactly as alone:
    ``power`` gets the group's rows (G, D), times (G, m) and lengths (G, 1) and returns (G, ...),
    a function of each time alone. Passes hold at most :data:`ENERGY_PASS` samples: the group's
    rows a few at a time (each row's mean as in one pass), and a span of more steps than that in
    slices whose sums are added (the mean then rounds as a sum of slice sums, within 1e-15 of
    one pass's)."""
    out = torch.empty(params.shape[0], dtype=params.dtype, device=params.device)
    for n, rows in step_groups(lengths, dt).items():
        stop.check()
        if rows.numel() * n <= ENERGY_PASS:  # one pass (the common case)
            out[rows] = _mean_of(power, params, lengths, rows, n, midpoint)
            continue
        stop.phase("energy")
        per = max(1, ENERGY_PASS // n)  # rows per pass
        for r0 in range(0, rows.numel(), per):
            stop.check()
            out[rows[r0 : r0 + per]] = _mean_of(power, params, lengths, rows[r0 : r0 + per], n, midpoint)
    return out


def _mean_of(
    power: Callable[[Tensor, Tensor, Tensor], Tensor],
    params: Tensor,
    lengths: Tensor,
    rows: Tensor,
    n: int,
    midpoint: bool,
) -> Tensor:
    """:func:`sampled_mean` of the designs ``rows`` of one step count ``n``: one pass, or slices of
    :data:`ENERGY_PASS` steps whose sums are added (a stop check between them)."""
    length = lengths.index_select(0, rows)[:, None]
    sub = params.index_select(0, rows)
    if n <= ENERGY_PASS:
        return power(sub, sample_steps(length, n, midpoint), length).mean(-1)
    total, count = 0.0, 0
    for j0 in range(0, n, ENERGY_PASS):
        stop.check()
        part = power(sub, sample_steps(length, n, midpoint, j0, min(n, j0 + ENERGY_PASS)), length)
        total, count = total + part.sum(-1), count + part.shape[-1]
    return total / count


def sign_of(negative: Tensor, like: Tensor) -> Tensor:
    """-1 where ``negative`` else +1, in the dtype of ``like`` (torch.where on floats gives float32)."""
    return 1.0 - 2.0 * negative.to(like.dtype)
