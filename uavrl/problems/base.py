"""What a problem is: an objective in physical units, a feasibility rule, an order, a reward.

A problem is one :class:`Problem` subclass (registered with :func:`register_problem`) plus one YAML
in ``conf/problem/``. It turns an :class:`~uavrl.physics.Evaluation` into *scores* (a dict of (B,)
tensors holding at least ``objective`` in :attr:`Problem.unit`, ``feasible`` and whatever else it
reports), orders designs (:meth:`Problem.order`: feasible first, then the objective, then its
tie-break), and gives the MDP's reward (eq. 20-23). Every solver chooses its best design through
:meth:`Problem.order`, so the rules are the same for TD3, the optimisers and the ground truth.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

from uavrl.core.errors import ConfigError
from uavrl.core.lazy import lazy_import
from uavrl.core.registry import Registry
from uavrl.physics import Evaluation
from uavrl.core.settings import Settings, setting

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

Scores = dict[str, "Tensor"]
"""Per-design numbers of a problem: (B,) tensors; ``objective`` and ``feasible`` always present."""

SAME_TOL = 1e-9
"""Objectives closer than this (in the objective's unit, or as a fraction where the gap is relative)
are the same number to rounding: the same design evaluated twice."""

FLIGHT_PENALTY = 100.0
"""What the search adds to a design's reward objective per second of a period that a UAV spends
outside binding flight limits (``flight.enforce``), in the objective's unit (W or s): a design 1 s
outside in 1000 s pays 100 W, one always outside 1e5, so a solver is led back within the limits
while a feasible design is never penalised (results still rank feasible designs first)."""
REWARD_FLOOR = -1e6
"""The reward is floored here so an infinite power (a UAV at rest) still gives the critic a finite target."""


@dataclass(frozen=True)
class ProblemConfig(Settings):
    """``problem.*`` common to every problem: its name, its class (``kind``) and the reward's scale."""

    section = "problem"

    name: str = setting("P1", doc="the problem's name in reports (P1 ... P4, or your own)")
    kind: str = setting("min_power", doc="which problem class: a key of uavrl.problems.PROBLEMS")
    reward_scale: float = setting(0.01, doc="reward = -reward_scale x objective (per unit of the objective)", gt=0.0)


class Problem(ABC):
    """One optimisation problem over the designs of a family."""

    kind: ClassVar[str]
    unit: ClassVar[str]
    """Unit of the objective: ``W`` (average power) or ``s`` (worst T_max)."""
    Config: ClassVar[type[ProblemConfig]] = ProblemConfig
    score_keys: ClassVar[tuple[str, ...]] = ("objective", "avg_power_w", "tmax_worst_s", "flight_outside_s")
    """The float scores the problem reports per design (``feasible`` is always reported too)."""
    doc: ClassVar[str] = ""

    def __init__(self, config: ProblemConfig) -> None:
        self.config = config
        self.name = config.name

    @abstractmethod
    def objective(self, ev: Evaluation) -> Tensor:
        """What the problem minimises for each design, (B,), in :attr:`unit`."""

    def feasible(self, ev: Evaluation) -> Tensor:
        """(B,) bool: which designs meet the problem's constraints (all, unless it has some)."""
        return torch.ones(len(ev), dtype=torch.bool)

    def score(self, ev: Evaluation) -> Scores:
        """The scores of every design: ``objective``, ``feasible``, ``avg_power_w``, ``tmax_worst_s``, ...

        ``feasible`` is the problem's own rule and, with ``flight.enforce``, the flight limits
        (:meth:`~uavrl.physics.Evaluation.flight_feasible`): the limits bind in every problem."""
        feasible = self.feasible(ev) & ev.flight_feasible()
        outside = (
            ev.envelope()["time_outside_s"].to(torch.float64)
            if ev.flight.enforce
            else torch.zeros(len(ev), dtype=torch.float64)
        )
        return {
            "objective": self.objective(ev).to(torch.float64),
            "feasible": feasible,
            "avg_power_w": ev.avg_power_w.to(torch.float64),
            "tmax_worst_s": ev.cov.tmax_worst.to(torch.float64),
            "flight_outside_s": outside,
        }

    def tie_break(self, scores: Scores) -> Tensor:
        """Second key of the order among designs with the same objective (none by default)."""
        return torch.zeros_like(scores["objective"])

    def order(self, scores: Scores) -> list[Tensor]:
        """Sort keys, most significant first, smaller is better: infeasible last, then the
        objective (NaN counts as +inf), then :meth:`tie_break`."""
        obj = nan_as_inf(scores["objective"])
        tie = nan_as_inf(self.tie_break(scores))
        return [(~scores["feasible"].bool()).to(torch.float64), obj, tie]

    def ranked_on(self, feasible: bool) -> tuple[str, str]:
        """What :meth:`order` ranks designs of this feasibility on after feasibility (its second key),
        in words, and its unit: the objective in :attr:`unit` (a problem whose order ranks infeasible
        designs on something else says so: P4, their worst T_max in s)."""
        return "objective", self.unit

    def best_words(self, scores: dict[str, Any]) -> str:
        """The best design so far in words, by what :meth:`order` ranks it on (a progress bar's
        ``best``, at the search resolution): its objective in :attr:`unit`, marked if infeasible."""
        text = f"best {float(scores['objective']):.5g} {self.unit}"
        return text if bool(scores["feasible"]) else text + " (infeasible)"

    def robust_candidates(self, front: list[Any], keep: int) -> list[Any]:
        """Designs of the energy-outage front (candidates sorted by worst T_max) worth validating
        besides the best few (none by default)."""
        return []

    def reward_objective(self, scores: Scores) -> Tensor:
        """The number the reward penalises and every solver minimises: the objective, plus
        :data:`FLIGHT_PENALTY` per second outside binding flight limits (a problem may add its own
        penalty to this; scores without ``flight_outside_s``, built by hand, carry none)."""
        outside = scores.get("flight_outside_s")
        return scores["objective"] if outside is None else scores["objective"] + FLIGHT_PENALTY * outside

    def reward(self, scores: Scores) -> Tensor:
        """Eq. (20)-(22): minus the reward objective, scaled; floored at :data:`REWARD_FLOOR`."""
        r = -self.config.reward_scale * self.reward_objective(scores)
        return torch.nan_to_num(r, nan=REWARD_FLOOR, neginf=REWARD_FLOOR).clamp(min=REWARD_FLOOR)

    def describe(self) -> dict[str, object]:
        """The problem's settings for ``result.json``."""
        return {"name": self.name, "kind": self.kind, "objective_unit": self.unit}

    # ---- how a comparison measures a solver against the ground truth (uavrl.compare) ------------
    relative_gap: ClassVar[bool] = False
    """Whether the gap to the ground truth is relative to it, in % (energies: a watt means little
    alone), or a difference in :attr:`unit` (outages: seconds of worst T_max, % of P_c ...)."""

    @classmethod
    def gap(cls, objective: float, truth: float) -> float:
        """How much worse ``objective`` is than the ground truth's ``truth`` (both in :attr:`unit`;
        > 0: worse), in :meth:`gap_unit`."""
        if cls.relative_gap:
            return 100.0 * (objective - truth) / max(abs(truth), 1e-300)
        return objective - truth

    @classmethod
    def gap_unit(cls) -> str:
        """The unit of :meth:`gap`: ``%`` of the ground truth, or the objective's unit."""
        return "%" if cls.relative_gap else cls.unit

    @classmethod
    def target(cls, truth: float, within: float) -> float:
        """The objective (in :attr:`unit`) a solver's best-so-far must reach to have found the ground
        truth's ``truth``: within the fraction ``within`` of it (relative gaps), else to rounding."""
        if cls.relative_gap:
            return truth + within * abs(truth)
        return truth + SAME_TOL

    @classmethod
    def beats(cls, objective: float, truth: float) -> bool:
        """Whether ``objective`` is better than the ground truth's ``truth`` by more than rounding."""
        return objective < truth - SAME_TOL * (abs(truth) if cls.relative_gap else 1.0)

    @classmethod
    def format_gap(cls, gap: float) -> str:
        """A gap as a report cell (``+1.23 %``, ``+4 s``)."""
        return f"{gap:+.2f} %" if cls.relative_gap else f"{gap:+.3g} {cls.unit}"


def nan_as_inf(x: Tensor) -> Tensor:
    """``x`` in float64 with NaN read as +inf (worst); infinities stay infinite."""
    x = x.to(torch.float64)
    return torch.where(torch.isnan(x), torch.full_like(x, math.inf), x)


def rank(problem: Problem, scores: Scores) -> Tensor:
    """Indices of the designs from best to worst under :meth:`Problem.order` (stable: the first of
    equals comes first)."""
    idx = torch.arange(scores["objective"].shape[0])
    for key in reversed(problem.order(scores)):  # stable sorts from the least significant key
        idx = idx[torch.sort(key[idx], stable=True).indices]
    return idx


def best_index(problem: Problem, scores: Scores) -> int:
    """Index of the best design of a batch under :meth:`Problem.order`."""
    return int(rank(problem, scores)[0])


PROBLEMS: Registry[type[Problem]] = Registry("problem kind", key="kind")
"""Problem class by ``problem.kind``. Built-in: ``min_power`` (P1, P2), ``min_outage`` (P3a, P3b),
``min_power_outage_cap`` (P4)."""

P = TypeVar("P", bound=type[Problem])


def register_problem(cls: P) -> P:
    """Class decorator: make a :class:`Problem` subclass selectable as ``problem.kind=<cls.kind>``."""
    return PROBLEMS.register(cls)


def make_problem(config: ProblemConfig) -> Problem:
    """Build the problem a (validated) config names."""
    cls = PROBLEMS.choose(config.kind, "problem.kind")
    if not isinstance(config, cls.Config):
        raise ConfigError(f"problem.kind={config.kind!r} needs the settings of {cls.Config.__name__}")
    return cls(config)
