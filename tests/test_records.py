"""The typed result contract (uavrl/reporting/records.py): ``result.json`` written from objects and read back.

Every run writes ``SolverResult.to_json()``; the studies read ``SolverResult.from_json``. The JSON is
the contract with files already on disk, so the round trip must be exact (as data, and in key order),
the keys must stay the ones result.json has always had, and a solver's own additions must land in
the typed field they name (``validation_evaluations`` of the scan) or in ``extra``.
"""

from __future__ import annotations

import json
import math

import pytest
import torch

from uavrl.configuration.config import compose
from uavrl.problems import BestTracker
from uavrl.reporting.records import DesignRecord, Resolution, SolverResult, TracePoint
from uavrl.reporting.results import solver_result, summary_line, validate
from uavrl.solvers.common import search_setup

KEYS = {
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
    "least_tmax",
}
"""result.json's keys before any solver's additions (docs/results.md's schema; users' scripts read them)."""


@pytest.fixture(scope="module")
def made():
    """A P4 search on the spiral over a handful of designs at a coarse resolution, its result built
    as every solver builds it, with a solver's additions (one of them a typed key)."""
    s = search_setup(
        compose(
            "optimize",
            ["problem=P4", "problem.t_th=60", "env.grid_n=11", "env.dt=10", "coverage.grid_n=15", "coverage.dt=10"],
        )
    )
    from uavrl.physics import evaluate_designs

    tracker = BestTracker(s.problem)
    designs = torch.tensor([[0.5, 10.0], [0.8, 20.0], [1.0, 40.0], [0.6, 70.0]], dtype=torch.float64)
    designs = torch.cat([designs, s.phys.design[:, 2:].expand(len(designs), -1)], 1)
    for row in designs:
        ev = evaluate_designs(s.phys.curve, row[None], s.phys.energy, s.spec, s.phys.device, s.phys.flight)
        tracker.update(row[None], s.problem.score(ev))
    tracker.close_trace()
    val = validate(s.phys, s.problem, tracker.candidates())
    result = solver_result(
        "optimizer",
        "cmaes",
        s.phys,
        s.problem,
        tracker,
        val,
        s.spec,
        7,
        budget=4,
        library="cma",
        validation_evaluations=99,
        greedy_final=val.record(0, s.problem),
    )
    return s, tracker, val, result


def test_a_result_round_trips_exactly_through_its_json(made):
    *_, result = made
    data = json.loads(json.dumps(result.to_json()))  # as written to and read from result.json
    back = SolverResult.from_json(data)
    assert back.to_json() == data and list(back.to_json()) == list(data)
    assert [list(c.to_json()) for c in back.candidates] == [list(c) for c in data["candidates"]]
    assert back.best == result.best and back.trace == [TracePoint.from_json(p) for p in data["trace"]]


def test_the_json_keys_are_result_jsons_and_additions_land_where_they_belong(made):
    s, tracker, val, result = made
    data = result.to_json()
    assert set(data) == KEYS | {"budget", "library", "greedy_final"}
    # a solver's addition that names a typed field replaces it (the scan counts its polish evaluations)
    assert result.validation_evaluations == 99 and "validation_evaluations" not in result.extra
    assert result.extra == {"budget": 4, "library": "cma", "greedy_final": val.record(0, s.problem)}
    assert data["search_resolution"] == {"grid_n": 11, "dt_s": 10.0} and result.report_resolution == Resolution(
        15, 10.0
    )
    # the validated best is the record the evaluator reports, with the problem's scores
    record = val.record(val.best, s.problem)
    assert data["best"] == record and result.best.objective == record["objective"]
    assert result.design == {n: record[n] for n in s.phys.curve.param_names}
    assert result.feasible is record["feasible"] and result.seed == 7 and result.t_th_s == 60.0


def test_the_trace_is_the_trackers_with_an_unseen_least_tmax_as_null(made):
    _, tracker, _, result = made
    assert result.trace == tracker.trace and result.evaluations == tracker.evaluations == 4
    assert [p.to_json()[:4] for p in result.trace] == [
        [t.evaluations, t.wall_s, t.objective, t.feasible] for t in tracker.trace
    ]
    none_yet = TracePoint(3, 0.5, 120.0, False, math.inf)
    assert none_yet.to_json() == [3, 0.5, 120.0, False, None]
    assert TracePoint.from_json([3, 0.5, 120.0, False, None]) == none_yet
    assert TracePoint.from_json([3, 0.5, 120.0, False]) == none_yet  # traces of four entries (older files)
    assert TracePoint.from_json([3, 0.5, 120.0, False, 41.5]).least_tmax_s == 41.5


def test_a_design_record_keeps_its_parameters_apart_from_its_numbers():
    data = {
        "k": 0.5,
        "zeta": 12.0,
        "avg_power_w": 120.5,
        "tmax_worst_s": 3.0,
        "coverage_min": 0.9,
        "objective": 120.5,
        "feasible": True,
        "flight_outside_s": 0.0,
        "search_objective": 119.0,
    }
    rec = DesignRecord.from_json(data, ["k", "zeta"])
    assert rec.design == {"k": 0.5, "zeta": 12.0} and rec.numbers == {"coverage_min": 0.9, "flight_outside_s": 0.0}
    assert (rec.objective, rec.feasible, rec.avg_power_w, rec.tmax_worst_s, rec.search_objective) == (
        120.5,
        True,
        120.5,
        3.0,
        119.0,
    )
    assert rec.to_json() == data and rec.flight == {}


def test_a_studys_annotation_is_kept_beside_the_result(made):
    *_, result = made
    known = result.with_extra(truth_kind="best_known", known_from="cmaes seed 7")
    assert known.extra["known_from"] == "cmaes seed 7" and "truth_kind" not in result.extra  # frozen: a copy
    assert SolverResult.from_json(known.to_json()).to_json() == known.to_json() == {**result.to_json(), **known.extra}


def test_the_last_line_reads_the_typed_result(made):
    *_, result = made
    line = summary_line(result, "runs/x")
    assert line.startswith("P4 on spiral (cmaes, seed 7): ") and line.endswith(" -> runs/x")
    assert line == summary_line(SolverResult.from_json(json.loads(json.dumps(result.to_json()))), "runs/x")
