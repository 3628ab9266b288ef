"""The ground truth and the solvers around it: refinement, validation, tie-break, box edges,
infeasible problems, the optimisers' budgets and the comparison, in-process and through the real
entry points (``python -m uavrl.scan | optimize | compare``) as subprocesses.

The subprocess runs of the default suite are started together, two at a time, before the first test
of the module (:func:`jobs`), so they overlap each other and the in-process tests.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import pytest
import torch

from uavrl.compare.report import headline_cell
from uavrl.compare.statistics import beats_truth
from uavrl.configuration.config import compose, settings
from uavrl.core.errors import ConfigError
from uavrl.envs.env_settings import EnvSettings
from uavrl.configuration.experiment import build_physics
from uavrl.solvers.refined_grid import ScanSettings, grid, grid_axes, search
from uavrl.solvers.objective import Objective, search_spec
from uavrl.physics import evaluate_designs
from uavrl.problems import (
    BestTracker,
    Candidate,
    MinOutage,
    MinPower,
    MinPowerOutageCap,
    OutageCapConfig,
    OutageConfig,
    ProblemConfig,
    best_index,
    rank,
)
from uavrl.reporting.records import SolverResult
from uavrl.reporting.results import EDGE_TOL, box_edges, solver_result, summary_line, validate, widenable

import helpers
from helpers import ENV, files, refused, strict

TINY = ["env.grid_n=11", "env.dt=10", "coverage.grid_n=11", "coverage.dt=10"]
SCAN = [*TINY, "scan.n=5"]
OPTIMIZERS = ["cmaes", "de", "sobol", "random", "tpe"]
BUDGET = 37  # awkward: no optimiser's batch (CMA-ES 6, DE 30, the others 16) divides it


def uavrl(entry: str, *args: str, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    """:func:`helpers.uavrl` as a process of its own (what these tests time and signal)."""
    return helpers.uavrl(entry, *args, cwd=cwd, timeout=timeout, separate=True)


# ---- the subprocess runs of the default suite, started together ---------------------------------
RUNS: dict[str, tuple[str, list[str]]] = {
    "scan_P2": ("scan", ["problem=P2", *SCAN]),
    "scan_P1": ("scan", ["problem=P1", *SCAN]),
    "scan_P4": ("scan", ["problem=P4", *SCAN]),
    **{f"optimize_{o}": ("optimize", [f"optimizer={o}", f"budget={BUDGET}", *TINY]) for o in OPTIMIZERS},
    "optimize_budget0": ("optimize", ["budget=0", *TINY]),
    "compare_m": ("compare", ["-m", "compare=quick"]),
    "compare_swept": ("compare", ["compare=quick", "seed=0,1"]),
}


@pytest.fixture(scope="module")
def jobs(tmp_path_factory):
    """``name -> (future of the finished process, its run folder, the cwd)`` for every entry of RUNS;
    each runs in its own empty cwd (so a refusal can be checked to write nothing)."""
    root = tmp_path_factory.mktemp("runs")
    pool = ThreadPoolExecutor(max_workers=2)
    out: dict[str, tuple[Future, Path, Path]] = {}
    for name, (entry, args) in RUNS.items():
        cwd = root / name
        cwd.mkdir()
        run = cwd / "run"
        extra = [f"compare.dir={run}"] if entry == "compare" else [f"hydra.run.dir={run}"]
        out[name] = (pool.submit(uavrl, entry, *args, *extra, cwd=cwd), run, cwd)
    yield out
    pool.shutdown(wait=True, cancel_futures=True)


@pytest.fixture(scope="module", autouse=True)
def start_runs_early(request):
    """Start the subprocess runs before the in-process tests when any selected test needs one, so
    the two overlap."""
    if any("jobs" in getattr(item, "fixturenames", ()) for item in request.session.items):
        request.getfixturevalue("jobs")


def finished(jobs, name: str) -> tuple[dict, subprocess.CompletedProcess]:
    future, run, _ = jobs[name]
    p = future.result()
    assert p.returncode == 0, p.stderr[-3000:]
    return strict(run / "result.json"), p


# ---- 1. refinement between grid points ----------------------------------------------------------
def planted(opt: torch.Tensor, width: torch.Tensor):
    """A smooth synthetic objective (separable, anisotropic quadratic bowl) with its minimum 100 at ``opt``."""
    calls = []

    def score(p: torch.Tensor) -> dict[str, torch.Tensor]:
        calls.append(p.shape[0])
        z = (p - opt) / width
        obj = 100.0 + 1000.0 * (z[:, 0] ** 2 + 3.0 * z[:, 1] ** 2)
        return {
            "objective": obj,
            "feasible": torch.ones(p.shape[0], dtype=torch.bool),
            "avg_power_w": obj,
            "tmax_worst_s": torch.zeros(p.shape[0], dtype=torch.float64),
        }

    return score, calls


@pytest.mark.parametrize("curve,optimum", [("spiral", (0.61, 23.3)), ("oval", (1410.0, 3290.0))])
@pytest.mark.parametrize("refine", ["zoom", "local"])
def test_refinement_finds_a_planted_optimum_between_grid_points(curve, optimum, refine):
    phys = build_physics(compose("scan", [f"curve={curve}"]))
    box = (
        phys.space.box
    )  # the real box of the searched k, zeta (spiral: [0.3, 1.2], [0, 70]) or a, b (oval: [0, 4000], [50, 4000])
    width = box[1] - box[0]
    opt = torch.tensor(optimum, dtype=torch.float64)
    s = ScanSettings(n=5, refine=refine, refine_top=2, zoom_n=9, zoom_levels=3, local_evals=200, validate=4)
    cell = width / (s.n - 1)
    axes = grid_axes(box, s.n)
    coarse = grid(axes)
    coarse = coarse[phys.curve.feasible(coarse)]
    # the planted optimum lies well between coarse points (at least a fifth of a cell from each axis value)
    for j in range(2):
        assert float((axes[j] - opt[j]).abs().min()) > 0.2 * float(cell[j])
    score, calls = planted(opt, width)
    problem = MinPower(ProblemConfig())
    tracker = BestTracker(problem, keep=s.validate)
    space = phys.space  # clamp into the box and onto a <= b, in the searched coordinates

    def project(x: torch.Tensor) -> torch.Tensor:
        return space.restrict(space.project(space.expand(x)))

    totals = []  # a progress bar's total after each step: the evaluations so far and the most to come
    search(score, tracker, project, phys.curve.feasible, box, s, lambda left: totals.append(tracker.evaluations + left))
    # every design scored was seen by the tracker, and the refinement stays within what it may spend
    assert tracker.evaluations == sum(calls)
    assert tracker.evaluations <= coarse.shape[0] + s.refine_evaluations(2)
    # the total never grows (each step only learns there is less to do) and ends at the work done
    assert totals[0] == coarse.shape[0] + s.refine_evaluations(2)
    assert all(a >= b for a, b in zip(totals, totals[1:])) and totals[-1] == tracker.evaluations, totals
    best = torch.tensor(tracker.best.params, dtype=torch.float64)
    coarse_best = float(score(coarse)["objective"].min())
    assert tracker.best.objective < coarse_best  # strictly better than any coarse point
    # Tolerance: the zoom's last grid has spacing h = cell * (2 / (zoom_n - 1))^zoom_levels = cell / 64
    # (each level spans +-one spacing of the level before). On a separable convex bowl the best point
    # of a product grid is the nearest grid value per coordinate, so every level's centre is within
    # h_level / 2 of the optimum, inside the next level's span, and the last within h / 2. Powell
    # (xtol 1e-6 of the box, 200 evaluations per point) must do at least as well.
    h = cell * (2.0 / (s.zoom_n - 1)) ** s.zoom_levels
    err = (best - opt).abs()
    assert bool((err <= 0.5 * h * (1 + 1e-9)).all()), (refine, best.tolist(), (err / h).tolist())


# ---- 2. validation drops a design feasible only at the training resolution ----------------------
@pytest.fixture(scope="module")
def p4_trap():
    """Real physics: a P4 cap T_th under which the training resolution's optimum of a 6 x 6 grid of
    spirals is feasible there (grid 11, dt 10 s) but not at the report resolution (grid 21, dt 2 s),
    while another design of the grid meets it at both."""
    cfg = compose("scan", ["problem=P4", "env.grid_n=11", "env.dt=10", "coverage.grid_n=21", "coverage.dt=2"])
    phys = build_physics(cfg)
    train = search_spec(phys, settings(EnvSettings, cfg.env, "env"))
    designs = phys.space.expand(grid(grid_axes(phys.space.box, 6)))  # tau at curve.tau
    coarse = evaluate_designs(phys.curve, designs, phys.energy, train)
    fine = evaluate_designs(phys.curve, designs, phys.energy, phys.coverage)
    for t_th in sorted(set(coarse.cov.tmax_worst.tolist())):
        problem = MinPowerOutageCap(OutageCapConfig(name="P4", kind="min_power_outage_cap", t_th=t_th))
        s = problem.score(coarse)
        i = best_index(problem, s)
        both = s["feasible"] & problem.feasible(fine)
        if bool(s["feasible"][i]) and not bool(both[i]) and bool(both.any()):
            return phys, train, designs, coarse, fine, problem, i
    pytest.fail("no cap found whose training-resolution optimum breaks it at the report resolution")


@pytest.mark.parametrize("keep", [1, 8])
def test_validation_drops_a_design_feasible_only_at_the_training_resolution(p4_trap, keep):
    phys, train, designs, coarse, fine, problem, trap = p4_trap
    tracker = BestTracker(problem, keep=keep)
    tracker.update(designs, Objective(phys, problem, train)(designs))
    assert tracker.best.params == designs[trap].tolist() and tracker.best.feasible  # the premise
    cands = tracker.candidates()
    # the least worst T_max design (ties: the least power), at the training resolution
    least = min(range(len(designs)), key=lambda i: (float(coarse.cov.tmax_worst[i]), float(coarse.avg_power_w[i])))
    assert designs[least].tolist() in [c.params for c in cands]
    val = validate(phys, problem, cands)
    best = val.ev.params[val.best].tolist()
    # what the report resolution says of the candidates (from the separate evaluation above)
    index = {tuple(designs[i].tolist()): i for i in range(len(designs))}
    ok = [
        index[tuple(c.params)]
        for c in cands
        if float(fine.cov.tmax_worst[index[tuple(c.params)]]) <= problem.config.t_th + 1e-9
    ]
    result = solver_result("scan", "test", phys, problem, tracker, val, train, None)
    assert result.design == dict(zip(phys.curve.param_names, best))
    assert result.feasible is bool(ok)
    assert best != designs[trap].tolist() or not result.feasible
    if ok:  # the cheapest candidate feasible at the report resolution
        assert best != designs[trap].tolist()
        cheapest = min(ok, key=lambda i: float(fine.avg_power_w[i]))
        assert best == designs[cheapest].tolist()
        # the physics is per design: another batch gives the same power to rounding (1e-12)
        assert result.best.objective == pytest.approx(float(fine.avg_power_w[cheapest]), rel=1e-12)
    if keep == 1:  # the pool is the trap alone: the least-T_max fallback and the front's robust picks are the rest
        robust = [c.params for c in problem.robust_candidates(tracker.front, 1)]
        want = {tuple(designs[trap].tolist()), tuple(designs[least].tolist()), *map(tuple, robust)}
        assert sorted(map(tuple, (c.params for c in cands))) == sorted(want)  # each design once


# ---- 3. tie-break -------------------------------------------------------------------------------
def outage(tie_break: bool) -> MinOutage:
    return MinOutage(OutageConfig(name="P3a", kind="min_outage", tie_break=tie_break))


def test_tie_break_orders_equal_worst_tmax_by_power():
    # designs: worse T_max, two equal T_max (the dearer first), and NaN (worst)
    scores = {
        "objective": torch.tensor([60.0, 50.0, 50.0, math.nan], dtype=torch.float64),
        "avg_power_w": torch.tensor([100.0, 300.0, 200.0, 1.0], dtype=torch.float64),
        "tmax_worst_s": torch.tensor([60.0, 50.0, 50.0, math.nan], dtype=torch.float64),
        "feasible": torch.ones(4, dtype=torch.bool),
    }
    on, off = outage(True), outage(False)
    assert rank(on, scores).tolist() == [2, 1, 0, 3]
    assert rank(off, scores).tolist() == [1, 2, 0, 3]  # stable: the first of equals
    assert torch.equal(on.order(scores)[2], scores["avg_power_w"])
    assert torch.equal(off.order(scores)[2], torch.zeros(4, dtype=torch.float64))
    assert best_index(on, scores) == 2 and best_index(off, scores) == 1


def test_tie_break_through_validate():
    phys = build_physics(compose("scan", ["problem=P3a", "coverage.grid_n=21", "coverage.dt=2"]))
    designs = phys.space.expand(grid(grid_axes(phys.space.box, 6)))  # tau at curve.tau
    ev = evaluate_designs(phys.curve, designs, phys.energy, phys.coverage)
    t, w = ev.cov.tmax_worst.tolist(), ev.avg_power_w.tolist()
    # T_max is a whole number of coverage.dt: equal worst T_max are equal floats
    pairs = [(i, j) for i in range(len(t)) for j in range(len(t)) if t[i] == t[j] and w[i] > w[j] * (1 + 1e-6)]
    assert pairs, "no two designs of the grid share a worst T_max"
    dear, cheap = min(pairs, key=lambda ij: t[ij[0]])
    # and a design cheaper than both but worse in T_max: the objective comes before the tie-break
    worse = [k for k in range(len(t)) if t[k] > t[dear] and w[k] < w[cheap]]
    assert worse, "no design of the grid is cheaper than the pair and worse in T_max"
    order = [dear, cheap, worse[0]]
    cands = [Candidate(designs[k].tolist(), {"objective": t[k]}, n + 1) for n, k in enumerate(order)]
    for tie_break, expect in ((True, cheap), (False, dear)):
        val = validate(phys, outage(tie_break), cands)
        assert val.ev.params[val.best].tolist() == designs[expect].tolist(), tie_break
        rec = val.record(val.best, outage(tie_break))
        assert rec["objective"] == t[dear] and rec["avg_power_w"] == pytest.approx(w[expect], rel=1e-12)


# ---- 4. box edges -------------------------------------------------------------------------------
def test_box_edges_unit_cases():
    phys = build_physics(compose("scan", ["problem=P2"]))  # oval box: a [0, 4000], b [50, 4000]
    wa, wb = 4000.0, 3950.0
    assert box_edges(phys, [2000.0, 3000.0]) == {}
    assert box_edges(phys, [0.0, 4000.0]) == {"a": "low", "b": "high"}
    assert box_edges(phys, [4000.0, 4000.0]) == {"a": "high", "b": "high"}
    assert box_edges(phys, [1000.0, 50.0]) == {"b": "low"}
    # within EDGE_TOL of the box width counts as on the edge; twice that does not
    assert box_edges(phys, [0.5 * EDGE_TOL * wa, 50.0 + 0.5 * EDGE_TOL * wb]) == {"a": "low", "b": "low"}
    assert box_edges(phys, [4000.0 - 0.5 * EDGE_TOL * wa, 4000.0 - 0.5 * EDGE_TOL * wb]) == {"a": "high", "b": "high"}
    assert box_edges(phys, [2 * EDGE_TOL * wa, 4000.0 - 2 * EDGE_TOL * wb]) == {}
    spiral = build_physics(compose("scan", ["problem=P1"]))  # k [0.3, 1.2], zeta [0, 70]
    assert box_edges(spiral, [0.3, 35.0]) == {"k": "low"}
    assert box_edges(spiral, [0.7, 70.0]) == {"zeta": "high"}


def test_box_edge_advice_can_be_followed():
    phys = build_physics(compose("scan", ["problem=P2"]))
    edges = box_edges(phys, [4000.0, 4000.0])  # the ring of radius rho: P2's optimum
    result = {
        "problem": {"name": "P2"},
        "curve": "oval",
        "solver": "scan_zoom",
        "objective_unit": "W",
        "feasible": True,
        "best": {"objective": 104.0, "avg_power_w": 104.0, "tmax_worst_s": 0.0, "feasible": True},
        "design": {"a": 4000.0, "b": 4000.0},
        "on_box_edge": edges,
        "box_edge_widenable": widenable(phys, [4000.0, 4000.0], edges),
        "candidates": [],
        "trace": [],
    }
    result = SolverResult.from_json(result)
    assert edges == {"a": "high", "b": "high"}
    if "widen curve.box" in summary_line(result):
        for j, name in enumerate(phys.curve.param_names):
            lo, hi = float(phys.box[0, j]), float(phys.box[1, j])
            if edges.get(name) == "high":  # the advice, followed: 10 % more room above
                build_physics(compose("scan", ["problem=P2", f"curve.box.{name}=[{lo},{hi + 0.1 * (hi - lo)}]"]))


def test_scan_flags_the_ring_at_the_box_edge(jobs):
    res, p = finished(jobs, "scan_P2")
    assert res["problem"]["name"] == "P2" and res["curve"] == "oval" and res["feasible"] is True
    assert res["on_box_edge"] == {"a": "high", "b": "high"}
    assert res["design"] == pytest.approx({"a": 4000.0, "b": 4000.0, "tau": 1000.0}, abs=1e-6)  # tau not searched
    assert res["searched"] == ["a", "b"]
    line = p.stdout.strip().splitlines()[-1]
    # a = b = rho: b is at the family's limit (b <= rho) and a cannot pass b (a <= b): no advice to widen
    assert "on the box edge (a at its high edge (the family's limit), b at its high edge (the family's limit))" in line
    assert "widen" not in line, line
    assert res["box_edge_widenable"] == {"a": False, "b": False}


def test_scan_interior_optimum_has_no_edge_flag(jobs):
    res, p = finished(jobs, "scan_P1")
    assert res["problem"]["name"] == "P1" and res["curve"] == "spiral" and res["feasible"] is True
    assert res["on_box_edge"] == {}
    lo, hi = (0.3, 0.0), (1.2, 70.0)
    for j, name in enumerate(("k", "zeta")):
        assert lo[j] < res["design"][name] < hi[j]
    line = p.stdout.strip().splitlines()[-1]
    assert "widen" not in line and "box edge" not in line, line


# ---- 5. an infeasible constrained problem -------------------------------------------------------
def test_scan_reports_an_infeasible_cap_as_infeasible(jobs):
    res, p = finished(jobs, "scan_P4")  # T_th = 1 s: no spiral of the box meets it
    assert res["problem"]["t_th_s"] == 1.0
    assert res["feasible"] is False and res["best"]["feasible"] is False
    assert all(c["feasible"] is False for c in res["candidates"])
    lt = res["least_tmax"]
    assert set(lt) >= {"k", "zeta", "tmax_worst_s", "avg_power_w"}
    assert isinstance(lt["tmax_worst_s"], float) and lt["tmax_worst_s"] > 1.0
    best = res["best"]
    # the closest design (least worst T_max at the report resolution), with its power as the objective,
    # not the penalised power + lambda_c x violations
    assert best["tmax_worst_s"] == min(c["tmax_worst_s"] for c in res["candidates"])
    assert best["objective"] == best["avg_power_w"]
    assert best["violations"] > 0
    assert res["candidates"][0]["k"] == res["design"]["k"] and res["candidates"][0]["zeta"] == res["design"]["zeta"]
    assert "INFEASIBLE" in p.stdout.strip().splitlines()[-1]


# ---- 6. the optimisers' budgets -----------------------------------------------------------------
@pytest.mark.parametrize("name", OPTIMIZERS)
def test_optimizer_spends_exactly_its_budget(jobs, name):
    res, _ = finished(jobs, f"optimize_{name}")
    assert res["solver"] == name and res["kind"] == "optimizer" and res["budget"] == BUDGET
    assert res["evaluations"] == BUDGET
    counts = [t[0] for t in res["trace"]]
    assert counts and counts == sorted(counts) and counts[-1] <= BUDGET
    assert counts[-1] == BUDGET  # close_trace: the curve runs to the end of the budget
    assert 1 <= res["validation_evaluations"] <= 4 + 1  # validate=4 (and the least-T_max design)
    box = {"k": (0.3, 1.2), "zeta": (0.0, 70.0), "tau": (1000.0, 1000.0)}  # tau is not searched: curve.tau
    assert all(box[k][0] <= v <= box[k][1] for k, v in res["design"].items())


def test_optimizer_refuses_a_zero_budget(jobs):
    future, _, cwd = jobs["optimize_budget0"]
    refused(future.result(), "optimize", "budget=0")
    assert files(cwd) == set()


# ---- 8. the comparison's refusals ---------------------------------------------------------------
@pytest.mark.parametrize("name,needle", [("compare_m", "leave out -m"), ("compare_swept", "seed=0,1")])
def test_compare_refuses_multirun_and_sweeps(jobs, name, needle):
    future, _, cwd = jobs[name]
    refused(future.result(), "compare", needle)
    assert files(cwd) == set()


# ---- 7. the quick comparison, end to end --------------------------------------------------------
def headline_rows(md: str) -> dict[str, dict[str, str]]:
    """``case -> {column: cell}`` of the headline table of COMPARE.md."""
    lines = md.splitlines()
    start = lines.index("## Gap to the ground truth (mean over seeds)") + 2
    table = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        table.append([c.strip() for c in line.strip().strip("|").split("|")])
    header, rows = table[0], table[2:]
    return {r[0]: dict(zip(header, r)) for r in rows}


def cpu_run(entry: str, *args: str, cwd: Path, timeout: float) -> tuple[subprocess.CompletedProcess, float]:
    """Run an entry point; returns the finished process and the CPU seconds (user + system) it used."""
    with open(cwd / "stdout.txt", "w") as o, open(cwd / "stderr.txt", "w") as e:
        proc = subprocess.Popen([sys.executable, "-m", f"uavrl.{entry}", *args], cwd=cwd, stdout=o, stderr=e, env=ENV)
        timer = threading.Timer(timeout, proc.kill)
        timer.start()
        try:
            _, status, usage = os.wait4(proc.pid, 0)
        finally:
            timer.cancel()
    proc.returncode = os.waitstatus_to_exitcode(status)
    done = subprocess.CompletedProcess(
        proc.args, proc.returncode, (cwd / "stdout.txt").read_text(), (cwd / "stderr.txt").read_text()
    )
    return done, usage.ru_utime + usage.ru_stime


@pytest.mark.slow
def test_quick_comparison_end_to_end_and_rerun(tmp_path):
    out = tmp_path / "cmp"
    p, first = cpu_run("compare", "compare=quick", f"compare.dir={out}", cwd=tmp_path, timeout=1200)
    assert p.returncode == 0, p.stderr[-3000:]
    preset = compose("compare", ["compare=quick"]).compare
    cases, solvers, seeds = list(preset.cases), list(preset.solvers), int(preset.seeds)
    assert (out / "COMPARE.md").is_file() and (out / "compare.json").is_file()
    report = strict(out / "compare.json")
    # every job's result.json is read back as the typed result and written again exactly (uavrl/reporting/records.py)
    written = sorted(out.rglob("result.json"))
    assert len(written) >= len(solvers) * seeds
    for f in written:
        data = json.loads(f.read_text())
        assert SolverResult.from_json(data).to_json() == data, f
    md = (out / "COMPARE.md").read_text()
    assert report["missing"] == []
    assert list(report["cases"]) == cases
    rows = headline_rows(md)
    assert list(rows) == cases
    for case in cases:
        c = report["cases"][case]
        assert list(c["solvers"]) == solvers
        assert list(rows[case])[2:] == solvers
        for solver in solvers:
            s = c["solvers"][solver]
            assert s["n"] == seeds
            assert rows[case][solver] == headline_cell(c, s), (case, solver)
        assert (out / f"convergence_{case}.png").stat().st_size > 0
    # the infeasible case reads as such, the others as gaps
    assert report["cases"]["P4_spiral_infeasible"]["truth"]["feasible"] is False
    assert rows["P4_spiral_infeasible"]["ground truth"].startswith("infeasible")
    # a second run of the same command runs nothing again
    folders = sorted({f.parent for f in out.rglob("run.json")})
    assert len(folders) == len(cases) * (1 + len(solvers) * seeds)
    before = {f: ((f / "run.json").read_bytes(), (f / "result.json").read_bytes()) for f in folders}
    assert p.stderr.count("run folder: ") == len(folders)  # every job computed once
    p2, second = cpu_run("compare", "compare=quick", f"compare.dir={out}", cwd=tmp_path, timeout=1200)
    assert p2.returncode == 0, p2.stderr[-3000:]
    assert {f: ((f / "run.json").read_bytes(), (f / "result.json").read_bytes()) for f in folders} == before
    assert p2.stderr.count("is finished and nothing changed: nothing to do") == len(folders)
    assert "run folder: " not in p2.stderr  # no job computed
    # The second run repeats the first's config work (composing and validating every job, about two
    # thirds of the first's CPU time on 2 cores) and none of its computation: it must use less CPU.
    # (CPU time, not wall time: other processes on the machine do not inflate it.)
    assert second < first, (first, second)
    assert strict(out / "compare.json")["cases"] == report["cases"]
    # the folder keeps the settings its jobs ran with: a report or a re-run under other ones is refused
    for args in (["only_assemble=true", "compare.budget=128"], ["compare.budget=128"], ["env.grid_n=13"]):
        p3 = uavrl("compare", "compare=quick", f"compare.dir={out}", *args, cwd=tmp_path)
        refused(p3, "compare")
    assert strict(out / "compare.json")["settings"]["budget"] == preset.budget


def _case(unit: str, objective: float, feasible: bool, tmax: float, seeds: list[tuple[float, bool, float]]):
    rows = [
        {"seed": i, "objective": o, "feasible": f, "tmax_worst_s": t, "design": {"k": 0.5}}
        for i, (o, f, t) in enumerate(seeds)
    ]
    kind = {"W": "min_power", "s": "min_outage"}[unit]
    return {
        "truth": {
            "objective": objective,
            "feasible": feasible,
            "unit": unit,
            "tmax_worst_s": tmax,
            "problem": {"name": kind, "kind": kind},
        },
        "solvers": {"cmaes": {"seeds": rows}},
    }


def test_compare_lists_every_seed_that_beats_the_ground_truth():
    report = {
        "cases": {
            # an energy lower by 1e-9 of itself is rounding of the same design; 1e-7 is a better design
            "E": _case(
                "W", 100.0, True, 5.0, [(100.0 - 1e-8, True, 5.0), (100.0 - 1e-5, True, 5.0), (50.0, False, 9.0)]
            ),  # an infeasible design beats nothing
            # an outage lower by one time step beats the ground truth
            "T": _case("s", 34.2, True, 34.2, [(34.1, True, 34.1), (34.2, True, 34.2)]),
            # an infeasible case: a feasible design, or a lower least worst T_max, beats it
            "I": _case("W", 3000.0, False, 34.1, [(900.0, True, 0.5), (9000.0, False, 34.0), (80.0, False, 40.0)]),
        }
    }
    got = {(b["case"], b["seed"]): b["by"] for b in beats_truth(report)}
    assert set(got) == {("E", 1), ("T", 0), ("I", 0), ("I", 1)}
    assert got[("E", 1)] == pytest.approx(-1e-5, rel=1e-6) and got[("T", 0)] == pytest.approx(-0.1)
    assert got[("I", 1)] == pytest.approx(-0.1)


def test_a_comparison_folder_keeps_the_settings_its_jobs_ran_with(tmp_path):
    from dataclasses import replace as dc_replace

    from uavrl.compare.folder import RECORD, _record, check_record
    from uavrl.compare.settings import CompareSettings

    c = settings(CompareSettings, compose("compare", ["compare=quick"]).compare, "compare")
    out = tmp_path / "cmp"
    assert check_record(out, c, [], assemble_only=False) == c  # a new folder
    (out / "jobs").mkdir(parents=True)
    assert check_record(out, c, [], assemble_only=False) == c  # one of its own, from before the record
    (out / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="not a comparison's.*notes.txt"):
        check_record(out, c, [], assemble_only=False)
    (out / "notes.txt").unlink()
    (out / RECORD).write_text(json.dumps(_record(c, ["compare=quick", "env.grid_n=13"])))
    # a re-run must repeat the experiment; what is run or reported may change
    assert check_record(out, c, ["compare=quick", "env.grid_n=13", "compare.cases=[P1]"], assemble_only=False) == c
    for argv in (["compare=quick"], ["compare=quick", "env.grid_n=15"]):
        with pytest.raises(ConfigError, match="holds a comparison run with overrides"):
            check_record(out, c, argv, assemble_only=False)
    with pytest.raises(ConfigError, match="budget=256"):
        check_record(out, dc_replace(c, budget=128), ["compare=quick", "env.grid_n=13"], assemble_only=False)
    # only_assemble reports the recorded settings and takes no override of the experiment
    assert check_record(out, dc_replace(c, budget=128, seeds=9), ["only_assemble=true"], assemble_only=True) == c
    with pytest.raises(ConfigError, match="leave out compare.budget=128"):
        check_record(out, c, ["only_assemble=true", "compare.budget=128"], assemble_only=True)
    # the cases and solvers every run put into the folder (a union, in order) are what only_assemble
    # reports, unless the command line names some
    two = dc_replace(c, cases=("P2", "P1"), solvers=("de", "cmaes"))
    rec = _record(two, ["compare=quick"], _record(c, ["compare=quick"]))
    assert rec["cases"] == [*c.cases, "P2"] and rec["solvers"] == list(dict.fromkeys([*c.solvers, "de", "cmaes"]))
    (out / RECORD).write_text(json.dumps({**rec, "overrides": ["compare=quick", "env.grid_n=13"]}))
    got = check_record(out, dc_replace(c, cases=("P1",)), ["only_assemble=true"], assemble_only=True)
    assert got.cases == tuple(rec["cases"]) and got.solvers == tuple(rec["solvers"])
    mine = check_record(
        out, dc_replace(c, cases=("P2",)), ["only_assemble=true", "compare.cases=[P2]"], assemble_only=True
    )
    assert mine.cases == ("P2",) and mine.solvers == tuple(rec["solvers"])
    (out / RECORD).write_text("{")
    with pytest.raises(ConfigError, match="unreadable"):
        check_record(out, c, [], assemble_only=True)


def _summary_result(feasible: bool, **kw) -> SolverResult:
    """A result.json with the fields summary_line reads."""
    best = {
        "k": 0.525,
        "zeta": 59.5,
        "objective": 1389.59,
        "avg_power_w": 1389.59,
        "tmax_worst_s": 33.2,
        "feasible": feasible,
    }
    return SolverResult.from_json(
        {
            "problem": {"name": "P4", "kind": "min_power_outage_cap", "objective_unit": "W", "t_th_s": 1.0},
            "objective_unit": "W",
            "curve": "spiral",
            "solver": "td3",
            "seed": 3,
            "feasible": feasible,
            "design": {"k": 0.525, "zeta": 59.5},
            "candidates": [best, best],
            "best": best,
            "trace": [],
            "least_tmax": {"tmax_worst_s": 34.0},
            "on_box_edge": {},
            "flight": None,
            **kw,
        }
    )


def test_a_runs_last_line_names_the_result_the_seed_and_the_folder():
    line = summary_line(_summary_result(True), "runs/train/x")
    assert line.startswith(
        "P4 on spiral (td3, seed 3): best 1389.59 W at k=0.525, zeta=59.5 (report resolution: "
        "1389.59 W, worst T_max 33.2 s, feasible)"
    )
    assert line.endswith(" -> runs/train/x")


def test_an_unmet_cap_says_what_the_search_reached_and_what_to_try():
    """The design card's P4 on the spiral (T_th = 1 s): the line names the closest design's worst
    T_max as the cap to try (rounded up: 33.2 -> 34, a cap that design meets) and the other families."""
    line = summary_line(_summary_result(False))
    assert "INFEASIBLE" in line
    assert (
        "problem.t_th=1 s is below what this search reached on spiral: try problem.t_th=34 (the closest "
        "design's worst T_max), or curve=formation or curve=fourier or curve=oval" in line
    )
