"""Optimisation problems over trajectory designs: one class each, registered by ``problem.kind``.

Built in (:mod:`uavrl.problems.paper_problems`): ``min_power`` (P1, P2), ``min_outage`` (P3a, P3b),
``min_power_outage_cap`` (P4). :class:`BestTracker` is the best-so-far bookkeeping every solver shares.
"""

from uavrl.problems.base import (
    PROBLEMS,
    REWARD_FLOOR,
    Problem,
    ProblemConfig,
    Scores,
    best_index,
    make_problem,
    rank,
    register_problem,
)
from uavrl.problems.paper_problems import (
    MinOutage,
    MinPower,
    MinPowerOutageCap,
    OutageCapConfig,
    OutageConfig,
)
from uavrl.problems.tracker import BestTracker, Candidate, TracePoint

__all__ = [
    "PROBLEMS",
    "REWARD_FLOOR",
    "BestTracker",
    "Candidate",
    "MinOutage",
    "MinPower",
    "MinPowerOutageCap",
    "OutageCapConfig",
    "OutageConfig",
    "Problem",
    "ProblemConfig",
    "Scores",
    "TracePoint",
    "best_index",
    "make_problem",
    "rank",
    "register_problem",
]
