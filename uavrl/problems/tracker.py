"""The best-so-far bookkeeping every solver shares (TD3, DDPG, the optimisers, the ground truth).

:class:`BestTracker` sees every evaluated design in the order the solver evaluated it and keeps

* the best few distinct designs under the problem's order (they are re-evaluated at the report
  resolution at the end);
* the energy-outage front of everything seen: the designs no other beats in both worst T_max and
  average power (its first is the design closest to an outage cap, the least worst T_max); the
  problem may draw more designs to validate from it (:meth:`Problem.robust_candidates`: P4 takes
  the cheapest ones with margins below its cap, since a design just under the cap at the training
  resolution may break it at the report resolution);
* a trace of every improvement with the number of evaluations and the wall time it took, and the
  number the problem ranked the best on (:attr:`TracePoint.ranked`: what a convergence figure draws).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

from uavrl.core.lazy import lazy_import
from uavrl.problems.base import Problem, Scores

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor


@dataclass
class Candidate:
    """One evaluated design: its parameters, its scores (floats; ``feasible`` a bool) and the
    1-based index of the evaluation that produced it."""

    params: list[float]
    scores: dict[str, Any]
    evaluation: int

    @property
    def objective(self) -> float:
        return float(self.scores["objective"])

    @property
    def feasible(self) -> bool:
        return bool(self.scores["feasible"])


@dataclass(frozen=True)
class TracePoint:
    """The best design so far after ``evaluations`` evaluations and ``wall_s`` seconds (search
    resolution): its objective (the problem's unit; None when not a number), feasibility, the least
    worst T_max (s) seen so far (progress on infeasible constrained problems; inf while none is
    finite), and what the problem ranks it on among designs of its feasibility."""

    evaluations: int
    wall_s: float
    objective: float | None
    feasible: bool
    least_tmax_s: float = math.inf
    ranked: float | None = None
    """The best's :meth:`Problem.order` key after feasibility, in :meth:`Problem.ranked_on`'s unit: its
    objective, or P4's worst T_max in s before any design meets the cap. It never grows while the
    best's feasibility stays the same. None: a trace read from a checkpoint written before it was
    kept, or from a result.json (which does not hold it)."""

    def to_json(self) -> list[Any]:
        """``[evaluations, seconds, objective, feasible, least T_max or null]`` (result.json's trace)."""
        least = self.least_tmax_s if math.isfinite(self.least_tmax_s) else None
        return [self.evaluations, self.wall_s, self.objective, self.feasible, least]

    @classmethod
    def from_json(cls, point: list[Any]) -> TracePoint:
        """A point of result.json's trace (four entries in older files, five now)."""
        least = point[4] if len(point) > 4 else None
        return cls(point[0], point[1], point[2], point[3], math.inf if least is None else least)


def _key(problem: Problem, c: Candidate) -> tuple[float, ...]:
    scores = {k: torch.tensor([v], dtype=torch.bool if k == "feasible" else torch.float64) for k, v in c.scores.items()}
    return tuple(float(k[0]) for k in problem.order(scores))


@dataclass
class BestTracker:
    """Best designs seen so far under ``problem``'s order; see the module docstring."""

    problem: Problem
    keep: int = 8
    evaluations: int = 0
    pool: list[Candidate] = field(default_factory=list)
    front: list[Candidate] = field(default_factory=list)
    trace: list[TracePoint] = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)
    elapsed_before: float = 0.0

    @property
    def least_tmax(self) -> Candidate | None:
        """The design with the least worst T_max seen (the cheapest of those): the front's first."""
        return self.front[0] if self.front else None

    def candidates(self) -> list[Candidate]:
        """The designs worth validating: the best few, the one closest to the constraints (least
        worst T_max, a constrained problem's most robust fallback) and what the problem draws from
        the front (:meth:`Problem.robust_candidates`), each once."""
        extra = [self.least_tmax] if self.least_tmax is not None else []
        extra += self.problem.robust_candidates(self.front, self.keep)
        out, seen = [], set()
        for c in self.pool + extra:
            if tuple(c.params) not in seen:
                seen.add(tuple(c.params))
                out.append(c)
        return out

    @property
    def best(self) -> Candidate | None:
        """The best design so far (None before the first evaluation)."""
        return self.pool[0] if self.pool else None

    def best_words(self) -> str:
        """The best design so far in the problem's words (:meth:`Problem.best_words`; "" before the first)."""
        return self.problem.best_words(self.best.scores) if self.best else ""

    def wall_s(self) -> float:
        """Seconds since the tracker started (plus those of earlier sessions, after a resume)."""
        return self.elapsed_before + time.perf_counter() - self.started

    def update(self, params: Tensor, scores: Scores) -> None:
        """Record a batch of evaluated designs (one evaluation each), in the order they were evaluated."""
        params = params.detach().to("cpu", torch.float64).reshape(-1, params.shape[-1])
        m = params.shape[0]
        if m == 0:
            return
        cpu = {k: v.detach().to("cpu").reshape(-1) for k, v in scores.items()}
        keys = self.problem.order(cpu)
        now = self.wall_s()
        best_key = _key(self.problem, self.best) if self.best else None
        fresh = []
        for i in range(m):
            n = self.evaluations + i + 1
            cand = Candidate(
                [float(x) for x in params[i]],
                {k: (bool(v[i]) if v.dtype == torch.bool else float(v[i])) for k, v in cpu.items()},
                n,
            )
            key = tuple(float(k[i]) for k in keys)
            self._merge_front(cand)
            if best_key is None or key < best_key:
                best_key = key
                self.trace.append(TracePoint(n, now, cand.objective, cand.feasible, self._least(), key[1]))
            fresh.append((key, cand))
        self.evaluations += m
        pool = sorted([(_key(self.problem, c), c) for c in self.pool] + fresh, key=lambda kc: kc[0])
        seen, kept = set(), []
        for _, c in pool:
            p = tuple(c.params)
            if p not in seen:
                seen.add(p)
                kept.append(c)
            if len(kept) == self.keep:
                break
        self.pool = kept

    def _merge_front(self, cand: Candidate) -> None:
        """Insert ``cand`` into the (worst T_max, power) front: sorted by T_max rising, power falling;
        a design no cheaper than one with no more T_max is dominated (an equal one too)."""
        t, p = cand.scores.get("tmax_worst_s"), cand.scores.get("avg_power_w")
        if t is None or p is None or not (math.isfinite(t) and math.isfinite(p)):
            return
        front = self.front
        i = 0
        while i < len(front) and front[i].scores["tmax_worst_s"] < t:
            if front[i].scores["avg_power_w"] <= p:
                return
            i += 1
        if i < len(front) and front[i].scores["tmax_worst_s"] == t and front[i].scores["avg_power_w"] <= p:
            return
        j = i
        while j < len(front) and front[j].scores["avg_power_w"] >= p:  # T_max >= t, no cheaper: dominated
            j += 1
        self.front = front[:i] + [cand] + front[j:]

    def _least(self) -> float:
        t = self.least_tmax.scores.get("tmax_worst_s", math.inf) if self.least_tmax else math.inf
        return float(t) if t is not None and math.isfinite(t) else math.inf

    def count(self, n: int) -> None:
        """Count ``n`` evaluations whose designs the solver never saw (an environment's reset after
        the last collected step, say): they were spent all the same."""
        self.evaluations += int(n)

    def close_trace(self) -> None:
        """Add a last point at the final evaluation count (so curves run to the end of the budget)."""
        if self.best is not None and (not self.trace or self.trace[-1].evaluations < self.evaluations):
            self.trace.append(
                TracePoint(
                    self.evaluations,
                    self.wall_s(),
                    self.best.objective,
                    self.best.feasible,
                    self._least(),
                    _key(self.problem, self.best)[1],
                )
            )

    def state_dict(self) -> dict[str, Any]:
        """Everything but the problem, as plain JSON-able data (for checkpoints)."""
        return {
            "keep": self.keep,
            "evaluations": self.evaluations,
            "pool": [asdict(c) for c in self.pool],
            "front": [asdict(c) for c in self.front],
            "trace": [asdict(t) for t in self.trace],
            "wall_s": self.wall_s(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.keep = int(state["keep"])
        self.evaluations = int(state["evaluations"])
        self.pool = [Candidate(**c) for c in state["pool"]]
        self.front = [Candidate(**c) for c in state["front"]]
        self.trace = [TracePoint(**t) for t in state["trace"]]
        self.elapsed_before = float(state["wall_s"])
        self.started = time.perf_counter()
