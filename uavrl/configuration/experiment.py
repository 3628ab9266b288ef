"""From a composed config to the validated objects every entry point shares.

:func:`build_physics` turns ``scenario.*``, ``curve.*`` (incl. ``curve.box``), ``energy.*``,
``coverage.*`` and ``device`` into a :class:`Physics`; :func:`build_problem` turns ``problem.*`` into a
:class:`~uavrl.problems.Problem`. Nothing here computes: it checks every key and every rule that
spans keys, so an entry point can refuse bad input before it opens a run folder. No entry point
imports another; they all import this.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig

from uavrl.configuration.config import settings, typed_container
from uavrl.core.errors import ConfigError, as_number, check_choice
from uavrl.core.lazy import lazy_import
from uavrl.physics import CURVES, CoverageSpec, Curve, EnergySpec, FlightSpec, Scenario, make_curve
from uavrl.physics.coverage import check_resolution, resolve_backend
from uavrl.physics.curves.base import PER_UAV
from uavrl.physics.flight import check_enforceable, resolve_enforce
from uavrl.problems import PROBLEMS, Problem, make_problem
from uavrl.configuration.schema import curve_schema
from uavrl.core.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

DEVICES = ("cpu", "cuda")


@dataclass(frozen=True)
class RootConfig(Settings):
    """Keys every primary config has (``conf/<entry>.yaml``); its groups are validated by their classes."""

    device: str = setting("cpu", doc="where the physics (and networks) run", choices=DEVICES)
    resume: str | None = setting(None, doc="a run folder to continue, or auto", optional=True)


def seed_setting() -> Any:
    return setting(0, doc="seed of everything random in the run", ge=0, le=2**31 - 1, integer=True)


@dataclass(frozen=True)
class PhysicsConfig(RootConfig):
    """A primary config with the physics groups (``scenario``, ``energy``, ``coverage``, ``flight``) and ``limits``."""

    scenario: Any = None
    energy: Any = None
    coverage: Any = None
    flight: Any = None
    limits: Any = None


@dataclass(frozen=True)
class CurveConfig(PhysicsConfig):
    """... and a trajectory family (``curve``)."""

    curve: Any = None


TRUTHS = ("scan", "best_known", "certified")
"""What a case's ground truth is (``case.truth``; read by uavrl.compare)."""


@dataclass(frozen=True)
class CaseSettings(Settings):
    """``case.*``: a case (``conf/case/<name>.yaml``, an experiment preset of overrides: the problem,
    the family and what else it fixes) names itself; ``case=<name>`` selects one for every entry
    point whose config composes the ``case`` group (train, scan, optimize, compare, evaluate, frontier;
    plan, reproduce, paper_check and bench pose no single problem and refuse one)."""

    section = "case"

    name: str = setting("P1", doc="the case's name (its file in conf/case/)")
    label: str = setting("", doc="how reports name it")
    truth: str = setting(
        "scan",
        doc="scan: uavrl.scan's validated grid is the ground truth | best_known: the best "
        "validated design of every solver and seed (where no grid is affordable, D > 3) | "
        "certified: the optimum known in closed form and certified without a grid "
        "(one ring of curve=formation, uavrl.compare.truth.certified_truth)",
        choices=TRUTHS,
    )


@dataclass(frozen=True)
class SearchConfig(CurveConfig):
    """... and a problem searched at the training resolution (``env``, ``problem``) by a solver, and
    the case (``case=``) it comes from, if any."""

    env: Any = None
    problem: Any = None
    figures: bool = setting(True, doc="write the run's PNG figures (the numbers are written either way)")
    case: CaseSettings | None = setting(
        None, optional=True, doc="the case (case=<name>) the run's overrides come from; null: none"
    )


@dataclass(frozen=True)
class SeededSearchConfig(SearchConfig):
    seed: int = seed_setting()


@dataclass
class SearchSpace:
    """The parameters a solver searches (``curve.search``) inside the full design.

    Solvers move the searched coordinates (M, S) within their box (2, S); :meth:`expand` completes
    them with the unsearched parameters at their ``curve.<name>`` values into designs (M, D), which
    is what every objective, tracker and result holds. :meth:`project` never moves an unsearched one.
    """

    curve: Curve
    design: Tensor  # (1, D): the design named in curve.*
    full_box: Tensor  # (2, D): curve.box
    index: tuple[int, ...]  # columns of the searched parameters, in the family's order

    @property
    def names(self) -> tuple[str, ...]:
        """The searched parameters, in the family's order."""
        return tuple(self.curve.param_names[j] for j in self.index)

    @property
    def dim(self) -> int:
        """S, the number of searched parameters."""
        return len(self.index)

    @property
    def fixed(self) -> frozenset[str]:
        """The parameters no solver moves."""
        return frozenset(self.curve.param_names) - frozenset(self.names)

    @property
    def box(self) -> Tensor:
        """(2, S): the search box of the searched parameters."""
        return self.full_box[:, list(self.index)]

    def expand(self, x: Tensor) -> Tensor:
        """Searched coordinates (M, S) -> designs (M, D), the rest at their ``curve.*`` values."""
        x = torch.as_tensor(x, dtype=torch.float64).reshape(-1, self.dim)
        out = self.design.to(x.device).expand(x.shape[0], -1).clone()
        out[:, list(self.index)] = x
        return out

    def restrict(self, params: Tensor) -> Tensor:
        """Designs (M, D) -> their searched coordinates (M, S)."""
        return torch.as_tensor(params, dtype=torch.float64).reshape(-1, self.curve.dim)[:, list(self.index)]

    def project(self, params: Tensor) -> Tensor:
        """Designs (M, D) with the searched parameters clamped into the box and the design moved
        onto the family's feasible set (e.g. a <= b) by the searched parameters only."""
        params = torch.as_tensor(params, dtype=torch.float64).reshape(-1, self.curve.dim).clone()
        lo, hi = self.box.to(params.device)
        idx = list(self.index)
        params[:, idx] = torch.maximum(torch.minimum(params[:, idx], hi), lo)
        return self.curve.project(params, self.fixed)


@dataclass
class Physics:
    """Everything needed to evaluate designs."""

    scenario: Scenario
    curve: Curve
    design: Tensor  # (1, D): the design named in curve.*
    box: Tensor  # (2, D): rows low and high of curve.box
    energy: EnergySpec
    coverage: CoverageSpec  # the report resolution
    device: str
    space: SearchSpace  # what the solvers search (curve.search)
    flight: FlightSpec = FlightSpec()  # the fixed-wing limits (flight.*): reported, binding when enforced

    def extremes(self) -> Tensor:
        """(3, D): the design and the two ends of the searched box (the rest at the design): what
        sizes the windows and spans a search may meet (its shortest and longest tau)."""
        return extremes(self.space)

    def longest_tau(self) -> float:
        """The longest flight period in s a search may meet (the design's, or the searched box's top)."""
        return float(self.curve.tau_of(self.extremes()).max())

    def tau_names(self) -> dict[str, str]:
        """How a memory refusal names the setting behind :meth:`longest_tau` (the ``names`` of
        :func:`uavrl.shell.resources.check_evaluation`): where tau is searched and the box's top is the
        longest, the override of the box's top (``curve.box.tau=[<low>,{}]``); else ``curve.tau`` itself."""
        j = self.curve.tau_index
        if j not in self.space.index or float(self.box[1, j]) < float(self.design[0, j]):
            return {}
        return {"curve.tau": f"curve.box.tau=[{float(self.box[0, j]):g},{{:.6g}}]"}


def extremes(space: SearchSpace) -> Tensor:
    """See :meth:`Physics.extremes`."""
    return torch.cat((space.design, space.expand(space.box)))


def search_index(curve: Curve, names: Any) -> tuple[int, ...]:
    """Columns of the parameters ``curve.search`` lists (None: the family's own), in the family's
    order; a group name (a per-UAV schedule group of ``curve.per_uav``, ``T`` or ``theta``, or one
    of the family's :attr:`~uavrl.physics.curves.base.Curve.groups`) stands for all of its
    parameters. ConfigError for an empty list, an unknown or a repeated name."""
    if names is None:
        names = list(curve.own_names)
    names = [str(n) for n in names]
    members = curve.group_members()
    shown = f"curve.search=[{','.join(names)}]"
    names = [curve.param_names[j] if n in members else n for n in names for j in members.get(n, [None])]
    groups = [g for g in members if g not in curve.param_names]
    allowed = (
        ", ".join(curve.param_names)
        if len(curve.param_names) <= 12
        else f"{', '.join(curve.param_names[:6])}, ... {curve.param_names[-1]} ({curve.dim} parameters)"
    )
    if groups:
        allowed += (
            f" (or {' / '.join(groups)} for all of a group: {', '.join(f'{g} {len(members[g])}' for g in groups)})"
        )
    if not names:
        raise ConfigError(f"{shown}: allowed a non-empty list of {allowed}")
    for n in names:
        if n not in curve.param_names:
            raise ConfigError(f"{shown}: unknown parameter {n!r} of curve={curve.name}; allowed {allowed}")
        if names.count(n) > 1:
            raise ConfigError(f"{shown}: {n!r} is listed twice; list each of {allowed} at most once")
    return tuple(j for j, n in enumerate(curve.param_names) if n in names)


def build_curve(scenario: Scenario, node: DictConfig) -> tuple[Curve, Tensor, Tensor]:
    """The family ``curve.name`` with its options, settings and per-UAV schedule groups
    (``curve.per_uav``), the design in ``curve.*`` and ``curve.box``."""
    name = check_choice("curve.name", node.get("name"), CURVES)
    cls = CURVES[name]
    values = typed_container(node, curve_schema(cls), "curve")
    keys = {k: values[k] for k in (*cls.options, *(e.name for e in cls.extras))}
    curve = make_curve(name, scenario, per_uav=values["per_uav"] or (), **keys)
    grouped = _group_values(curve, values)
    row = [grouped[p] if p in grouped else as_number(f"curve.{p}", values[p]) for p in curve.param_names]
    curve.check_values([row], cross=True)  # refused before torch is imported (here and in the box)
    rows = []
    for param in curve.params:
        key = param.group or param.name
        lo_hi = values["box"][key]
        if lo_hi is None or (param.group and not lo_hi):  # box.tau left out, a group's []: the declared box
            lo_hi = list(param.box)
        if len(lo_hi) != 2:
            raise ConfigError(f"curve.box.{key}={lo_hi}: allowed [low, high], two numbers with low < high")
        lo, hi = (as_number(f"curve.box.{key}", x) for x in lo_hi)
        if not lo < hi:
            raise ConfigError(f"curve.box.{key}={lo_hi}: allowed [low, high] with low < high")
        rows.append((lo, hi))
    curve.check_values(list(zip(*rows)), where="curve.box {row} (0: lows, 1: highs): ")
    design = torch.tensor([row], dtype=torch.float64)
    curve.check_params(design)  # the cross-parameter rules
    box = torch.tensor(rows, dtype=torch.float64).T.contiguous()
    curve.check_params(box, where="curve.box {row} (0: lows, 1: highs): ", cross=False)
    return curve, design, box


def _group_values(curve: Curve, values: dict[str, Any]) -> dict[str, float]:
    """Grouped parameter name -> its value in ``curve.<group>`` or its default ([]), for the
    per-UAV schedule groups of ``curve.per_uav`` and the family's own groups (a family parameter
    made per-UAV, ``curve.per_uav=[k]``, starts every UAV at ``curve.k``); ConfigError for a
    schedule group's values given without the group, or a list of another length than the group's."""
    members = curve.group_members()
    out: dict[str, float] = {}
    for g in (g for g in curve.per_uav if g in type(curve).own_names):  # each UAV its own: curve.<g> for all
        for j in members[g]:
            out[curve.param_names[j]] = as_number(f"curve.{g}", values[g])
    for g in (*type(curve).per_uav_groups, *type(curve).groups):
        given = list(values.get(g) or [])
        if g not in members:
            if given:
                raise ConfigError(
                    f"curve.{g}={list(given)} needs curve.per_uav to list {g!r} "
                    f"(now [{','.join(curve.per_uav)}]): allowed curve.per_uav=[{g}]"
                )
            continue
        cols = members[g]
        if given and len(given) != len(cols):
            what = (
                f"scenario.N={curve.scenario.N} UAVs"
                if g in PER_UAV
                else f"the {len(cols)} parameters {curve.param_names[cols[0]]} ... {curve.param_names[cols[-1]]}"
            )
            raise ConfigError(
                f"curve.{g} has {len(given)} values for {what}: allowed a list of {len(cols)} (or [] for the defaults)"
            )
        for i, j in enumerate(cols):
            p = curve.params[j]
            out[p.name] = as_number(f"curve.{g}[{i}]", given[i]) if given else p.default
    return out


def check_device(device: str, spec: CoverageSpec, scenario: Scenario) -> str:
    """``device`` must exist here and suit ``coverage.backend``."""
    device = check_choice("device", device, DEVICES)
    if device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but no CUDA device is available: allowed device=cpu")
    resolve_backend(spec.backend, device, scenario.N)
    return device


def build_physics(cfg: DictConfig) -> Physics:
    """Validate the physics part of a composed config and build the objects it names: the settings
    of each group first (their refusals need no torch, uavrl/core/lazy.py), then the family and its
    design (tensors), then the rules across them."""
    scenario = settings(Scenario, cfg.scenario, "scenario")
    energy = settings(EnergySpec, cfg.energy, "energy")
    spec = settings(CoverageSpec, cfg.coverage, "coverage")
    flight_spec = settings(FlightSpec, cfg.flight, "flight") if "flight" in cfg else FlightSpec()
    curve, design, box = build_curve(scenario, cfg.curve)
    space = SearchSpace(curve, design, box, search_index(curve, cfg.curve.get("search")))
    corners = extremes(space)
    curve.check_energy_dt(energy.method, energy.dt, corners)
    check_resolution(curve, spec, params=corners)
    device = check_device(str(cfg.get("device", "cpu")), spec, scenario)
    flight = resolve_enforce(curve, flight_spec)
    check_enforceable(curve, flight)
    return Physics(scenario, curve, design, box, energy, spec, device, space, flight)


def check_searchable(phys: Physics) -> None:
    """A search ranks designs by their power, so it refuses a reading that is no closed flight's
    average (``curve.open_methods``: it can fall below the level-flight floor, docs/conventions.md)."""
    method = phys.curve.resolve_method(phys.energy.method)
    if method in phys.curve.open_methods:
        closed = [m for m in phys.curve.energy_methods if m not in phys.curve.open_methods]
        raise ConfigError(
            f"energy.method={method} (curve={phys.curve.name}) is not the average power of a closed "
            f"flight: it can fall below the level-flight floor "
            f"{phys.scenario.level_flight_min_power:.2f} W, so no search ranks by it (uavrl.evaluate "
            f"and uavrl.paper_check read it): allowed energy.method={', '.join(['default', *closed])}"
        )


def check_search_box(space: SearchSpace) -> None:
    """A search moves the searched parameters anywhere in ``curve.box``: it refuses a box from which
    a solver reaches a design the family refuses and cannot project back
    (:meth:`~uavrl.physics.curves.base.Curve.check_box`), before it starts rather than at that design."""
    space.curve.check_box(space.design, space.full_box, space.fixed)


def build_problem(cfg: DictConfig) -> Problem:
    """``problem.*`` -> the problem class its ``kind`` names, with its settings."""
    kind = check_choice("problem.kind", cfg.problem.get("kind"), PROBLEMS)
    return make_problem(settings(PROBLEMS[kind].Config, cfg.problem, "problem"))
