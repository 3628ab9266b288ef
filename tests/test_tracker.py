"""The shared best-so-far tracker: its order, its energy-outage front, and what it offers to validate."""

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from uavrl.problems import BestTracker, MinPowerOutageCap, OutageCapConfig, make_problem
from uavrl.problems.base import ProblemConfig

F64 = torch.float64


def scores(tmax, power, feasible=None):
    tmax, power = torch.tensor(tmax, dtype=F64), torch.tensor(power, dtype=F64)
    ok = torch.ones(len(tmax), dtype=torch.bool) if feasible is None else torch.tensor(feasible)
    return {"objective": power, "feasible": ok, "avg_power_w": power, "tmax_worst_s": tmax}


@settings(max_examples=60, deadline=None)
@given(
    pts=st.lists(st.tuples(st.integers(0, 40), st.integers(100, 400)), min_size=1, max_size=80),
    batch=st.integers(1, 17),
)
def test_front_is_the_non_dominated_set(pts, batch):
    # the front must equal the brute-force non-dominated set of every design seen, in any batching
    t = BestTracker(make_problem(ProblemConfig()))
    for i in range(0, len(pts), batch):
        chunk = pts[i : i + batch]
        params = torch.tensor([[float(j + i)] for j in range(len(chunk))], dtype=F64)
        t.update(params, scores([float(a) for a, _ in chunk], [float(b) for _, b in chunk]))
    distinct = set(pts)
    brute = sorted(p for p in distinct if not any(q != p and q[0] <= p[0] and q[1] <= p[1] for q in distinct))
    got = [(c.scores["tmax_worst_s"], c.scores["avg_power_w"]) for c in t.front]
    assert got == [(float(a), float(b)) for a, b in brute]
    assert t.least_tmax.scores["tmax_worst_s"] == min(a for a, _ in pts)
    assert t.evaluations == len(pts)


def test_p4_validates_the_cheapest_designs_with_margins_below_its_cap():
    # a front falling in power as T_max rises; cap 60 s: the 5 (keep) cheapest under the cap
    # (60, 59, 58.5, 57, 55), then the margins 0, 1, 2, 4, 8, 16, 32, 64 s add the cheapest front
    # design at T_max <= 60, 59, 58, 56, 52, 44, 28, -4 s not yet picked (52, 40), then the cheapest
    # over the cap (70)
    problem = make_problem(OutageCapConfig(name="P4", kind="min_power_outage_cap", t_th=60.0))
    assert isinstance(problem, MinPowerOutageCap)
    tmax = [40.0, 50.0, 52.0, 55.0, 57.0, 58.5, 59.0, 60.0, 70.0]
    power = [900.0, 700.0, 650.0, 600.0, 560.0, 540.0, 530.0, 520.0, 300.0]
    t = BestTracker(problem, keep=5)
    feasible = [x <= 60.0 for x in tmax]
    t.update(
        torch.tensor([[x] for x in tmax], dtype=F64),
        {**scores(tmax, power, feasible), "violations": torch.zeros(len(tmax), dtype=F64)},
    )
    picked = [c.scores["tmax_worst_s"] for c in problem.robust_candidates(t.front, t.keep)]
    assert picked == [60.0, 59.0, 58.5, 57.0, 55.0, 52.0, 40.0, 70.0]
    cands = [c.scores["tmax_worst_s"] for c in t.candidates()]
    assert 40.0 in cands and len(cands) == len(set(cands))  # the least T_max too, each design once
