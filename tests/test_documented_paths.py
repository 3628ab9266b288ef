"""Every documented path works, and no physically impossible number reaches a result or a ranking.

Partial reproductions (each ``reproduce.phases`` combination the docs offer), ``only_assemble`` over
copied-in job results, the one physics check (level-flight floor, window, fractions) and the open
``leg`` power reading, the hint an interrupted comparison prints, refusals before anything is written.
"""

from __future__ import annotations

import json
import math
import re
import shlex
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from helpers import ENV, TRAIN, files, refused, start, strict, uavrl

from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import check_searchable
from uavrl.physics import CURVES, CoverageSpec, EnergySpec, Scenario, evaluate_designs, make_curve
from uavrl.physics.evaluator import FLOOR_RTOL, impossible, record_fault, unreportable
from uavrl.reporting.results import result_fault

ROOT = Path(__file__).resolve().parent.parent
FLOOR = Scenario().level_flight_min_power
TAU = 1000.0  # s: the default curve.tau (Table 1)


# ---- partial reproductions ----------------------------------------------------------------------
def documented_phase_sets() -> list[str]:
    """Every ``reproduce.phases=[...]`` the docs, the README and the report's template offer."""
    texts = [
        p.read_text()
        for p in (*ROOT.glob("docs/*.md"), ROOT / "README.md", *ROOT.glob("uavrl/reproduce/templates/*.j2"))
    ]
    return sorted({m for t in texts for m in re.findall(r"reproduce\.phases=\[[a-z0-9_,]*\]", t)})


DOCUMENTED = [
    "reproduce.phases=[audit]",
    "reproduce.phases=[paper,front,front_tau_spiral,front_tau_oval,front_free,sweep_spiral,sweep_oval]",
    "reproduce.phases=[paper,truth,td3]",
    "reproduce.phases=[paper,truth]",
    "reproduce.phases=[tau_spiral,tau_oval]",
]


WITH_A_PLUGIN = {"reproduce.phases=[front,sweep_wobble]": "test_reproduce.py::test_a_reproduction_of_a_plugin_family"}
"""Documented phase sets of a plugin family (docs/extending.md), run by the named slow test."""


def test_the_documented_phase_sets_are_the_tested_ones():
    assert documented_phase_sets() == sorted([*DOCUMENTED, *WITH_A_PLUGIN])
    source = (ROOT / "tests" / "test_reproduce.py").read_text()
    for phases, test in WITH_A_PLUGIN.items():
        assert f"def {test.split('::')[1]}(" in source and f'"{phases}"' in source


@pytest.fixture
def inproc(capsys):
    """Run an entry point's ``main`` in this process (no interpreter start-up); returns (exit status,
    stderr). The signal handlers an entry point installs are put back afterwards."""
    import importlib

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def run(module: str, *argv: str) -> tuple[int, str]:
        capsys.readouterr()
        code = importlib.import_module(module).main(list(argv))
        return code, capsys.readouterr().err

    yield run
    for sig, handler in saved.items():
        signal.signal(sig, handler)


def _report(root: Path) -> tuple[str, dict]:
    return (root / "REPORT.md").read_text(), strict(root / "report.json")


@pytest.mark.parametrize("phases", [*DOCUMENTED, "reproduce.phases=[audit,paper]"])
def test_a_partial_reproduction_assembles_with_its_jobs_missing(tmp_path, phases, inproc):
    (tmp_path / "rep" / "jobs").mkdir(parents=True)
    code, err = inproc(
        "uavrl.reproduce.__main__", "reproduce=quick", phases, f"reproduce.dir={tmp_path / 'rep'}", "only_assemble=true"
    )
    assert code == 0, err[-3000:]
    md, model = _report(tmp_path / "rep")
    assert (
        "**Missing jobs**" in md
        and "jobs/truth/P1" in model["missing"]
        and (tmp_path / "rep" / "report.html").is_file()
    )


def test_the_paper_phase_alone_gives_a_report_with_its_numbers(tmp_path, inproc):
    """The paper's designs evaluated (phase ``paper``), no ground truth or TD3: the report shows the
    paper's designs under our physics and '-' for what did not run (this crashed the template)."""
    from uavrl.reproduce.plan import write_inputs
    from uavrl.reproduce.reproduce_settings import ReproduceSettings

    rep = tmp_path / "rep"
    write_inputs(ReproduceSettings(dir=str(rep)))
    for curve in ("spiral", "oval"):
        code, err = inproc(
            "uavrl.evaluate",
            f"curve={curve}",
            f"designs={rep / 'inputs' / f'paper_{curve}.csv'}",
            "coverage.grid_n=11",
            "coverage.dt=10",
            "max_plots=0",
            f"hydra.run.dir={rep / 'jobs' / 'paper' / curve}",
        )
        assert code == 0, err[-2000:]
    code, err = inproc(
        "uavrl.reproduce.__main__",
        "reproduce=quick",
        "reproduce.phases=[audit,paper]",
        f"reproduce.dir={rep}",
        "only_assemble=true",
    )
    assert code == 0, err[-3000:]
    md, model = _report(rep)
    first = model["rows"][0]
    assert first["ours_paper_design"]["avg_power_w"] > FLOOR and first["optimum"] is None and first["td3"] is None
    assert f"| {first['ours_paper_design']['avg_power_w']:.1f} |" in md
    assert "jobs/paper/spiral" not in model["missing"] and "jobs/truth/P1" in model["missing"]


@pytest.mark.slow
def test_every_documented_partial_reproduction_runs_at_the_quick_preset(tmp_path):
    """Each documented combination as a user types it, one after the other in one folder (a job
    folder records where its inputs are, so jobs do not move between reproductions): each phase
    computes once, a later combination skips the jobs an earlier one finished, and each writes its
    report with none of its own phases missing."""
    small = ["reproduce=quick", "reproduce.problems=[P1,P2]"]  # a problem of each family: tau_spiral, tau_oval
    rep = tmp_path / "rep"
    for phases in DOCUMENTED[:2] + ["reproduce.phases=[audit,paper]", *DOCUMENTED[2:]]:
        names = phases.split("[", 1)[1].rstrip("]").split(",")
        p = uavrl("reproduce", *small, phases, f"reproduce.dir={rep}", cwd=tmp_path, timeout=1200)
        assert p.returncode == 0, (phases, p.stderr[-3000:])
        assert "Traceback" not in p.stderr
        _, model = _report(rep)
        ran = {m.split("/")[1] for m in model["missing"]}
        folder = {"sweep_": "sweep", "front_": "front", "tau_": "tau"}  # phase -> its jobs' folder
        own = {next((f for pre, f in folder.items() if n.startswith(pre)), n) for n in names}
        assert not ran & own, (phases, model["missing"])


# ---- the one physics check ---------------------------------------------------------------------
def _one(x: float) -> torch.Tensor:
    return torch.tensor([x], dtype=torch.float64)


@pytest.mark.parametrize(
    "power,tmax,bad",
    [
        (FLOOR, 0.0, False),
        (FLOOR * (1 - 10 * FLOOR_RTOL), 0.0, True),
        (FLOOR * (1 - 0.5 * FLOOR_RTOL), 0.0, False),
        (-5.0, 0.0, True),
        (math.inf, 0.0, True),
        (math.nan, 0.0, True),
        (500.0, TAU, False),
        (500.0, TAU * (1 + 10 * FLOOR_RTOL), True),
        (500.0, -1e-9, True),
        (500.0, math.nan, True),
        (500.0, 5000.0, True),
    ],
)
def test_impossible_is_the_floor_and_the_window(power, tmax, bad):
    assert bool(impossible(_one(power), _one(tmax), TAU, FLOOR)) is bad


@pytest.mark.parametrize("pc,bad", [(0.0, False), (1.0, False), (1 + 1e-9, True), (-1e-9, True), (math.nan, True)])
def test_unreportable_adds_the_fractions(pc, bad):
    assert bool(unreportable(_one(200.0), _one(pc).reshape(1, 1), _one(1.0), TAU, FLOOR)) is bad


RECORD = {
    "avg_power_w": 104.2,
    "tmax_worst_s": 12.0,
    "coverage_min": 0.5,
    "coverage_mean": 0.9,
    "hole_fraction": 0.1,
    "objective": 104.2,
    "feasible": True,
}


@pytest.mark.parametrize(
    "key,value,needle",
    [
        ("avg_power_w", -5, "level-flight floor"),
        ("tmax_worst_s", 5000, "[0, 1000] s"),
        ("coverage_min", 1.5, "[0, 1]"),
        ("hole_fraction", -0.1, "[0, 1]"),
        ("coverage_mean", "x", "not a number"),
        ("avg_power_w", True, "not a number"),
        ("tmax_worst_s", math.nan, "[0, 1000] s"),
    ],
)
def test_record_fault_names_the_key(key, value, needle):
    assert record_fault(RECORD, TAU, FLOOR) is None
    why = record_fault({**RECORD, key: value}, TAU, FLOOR)
    assert why is not None and why.startswith(key) and needle in why


# ---- the open leg reading: flagged by evaluate, refused by every search -------------------------
def test_evaluate_flags_a_power_below_the_floor(tmp_path):
    run = tmp_path / "leg"
    p = uavrl(
        "evaluate",
        "energy.method=leg",
        "energy.dt=0.1",
        "coverage.grid_n=11",
        "coverage.dt=10",
        "max_plots=0",
        f"hydra.run.dir={run}",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    row = json.loads((run / "results.jsonl").read_text().splitlines()[0])
    assert row["avg_power_w"] == pytest.approx(-219.5, abs=0.05)  # docs/conventions.md's table
    assert row["below_level_flight_floor"] is True and "1 design(s) average below the level-flight floor" in p.stderr
    curve = make_curve("spiral", Scenario())
    cycle = evaluate_designs(
        curve,
        torch.tensor([[0.77, 13.4163]], dtype=torch.float64),
        EnergySpec("cycle", 0.1),
        CoverageSpec(grid_n=11, dt=10.0),
        "cpu",
    )
    assert cycle.summary(0)["below_level_flight_floor"] is False


def test_a_search_refuses_the_open_leg_reading_writing_nothing(tmp_path):
    run = tmp_path / "run"
    p = uavrl(
        "optimize",
        "problem=P1",
        "optimizer=random",
        "budget=8",
        "energy.method=leg",
        "energy.dt=0.1",
        f"hydra.run.dir={run}",
        cwd=tmp_path,
    )
    refused(p, "optimize", "energy.method=leg (curve=spiral) is not the average power of a closed flight")
    assert files(tmp_path) == set()


@pytest.mark.parametrize("entry", ["frontier", "scan", "train", "optimize"])
def test_every_search_checks_the_reading_before_it_plans(entry):
    """Each search's prepare (what runs before a folder exists) refuses the open reading."""
    import importlib

    from uavrl.configuration.config import compose

    module = importlib.import_module(f"uavrl.{entry}")
    prepare = getattr(module, "prepare", None) or module.ENTRY.prepare
    with pytest.raises(ConfigError, match=r"energy.method=leg \(curve=spiral\) is not the average power"):
        prepare(compose(entry, ["energy.method=leg", "coverage.grid_n=11", "coverage.dt=10"]))


class _Cfg:
    def __init__(self, curve: str, method: str, dt: float) -> None:
        self.curve, self.energy, self.scenario = make_curve(curve, Scenario()), EnergySpec(method, dt), Scenario()


@settings(max_examples=25, deadline=None)
@given(curve=st.sampled_from(sorted(CURVES)), data=st.data(), dt=st.sampled_from([0.01, 0.1, 1.0, 4.0, 10.0]))
def test_no_reading_a_search_accepts_averages_below_the_floor(curve, data, dt):
    """Property: under every energy reading a search accepts, no design in the box averages below the
    level-flight floor (so no result.json, which only searches and their validation write, holds one);
    the readings it refuses are exactly those that can."""
    cls = CURVES[curve]
    method = data.draw(st.sampled_from(cls.energy_methods))
    phys = _Cfg(curve, method, dt)
    declared = phys.curve.params  # the instance's: a family may build its design space per scenario
    u = data.draw(st.lists(st.floats(0.0, 1.0), min_size=len(declared), max_size=len(declared)))  # tau too
    box = [(p.box[0], p.box[1]) for p in declared]
    params = torch.tensor([[lo + x * (hi - lo) for (lo, hi), x in zip(box, u)]], dtype=torch.float64)
    params = phys.curve.project(params)
    try:
        check_searchable(phys)
    except ConfigError:
        assert method in cls.open_methods
        return
    power = phys.curve.average_power(params, method, dt)
    assert not bool(impossible(power, torch.zeros(1), TAU, FLOOR) & torch.isfinite(power))


# ---- only_assemble over copied-in results -------------------------------------------------------
TINY = [
    "compare=quick",
    "compare.cases=[P1]",
    "compare.solvers=[random]",
    "compare.seeds=1",
    "compare.budget=16",
    "scan.n=5",
    "scan.zoom_n=3",
    "scan.zoom_levels=1",
    "scan.validate=2",
    "scan.refine_top=2",
    "validate=2",
    "coverage.grid_n=11",
    "coverage.dt=10",
    "env.grid_n=11",
    "env.dt=10",
]


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    """A finished one-case, one-solver comparison (run in this process: no interpreter start-up)."""
    import uavrl.compare.__main__

    root = tmp_path_factory.mktemp("cmp")
    saved = sys.argv, {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        assert uavrl.compare.__main__.main([*TINY, f"compare.dir={root / 'c'}"]) == 0
    finally:
        sys.argv = saved[0]
        for sig, handler in saved[1].items():
            signal.signal(sig, handler)
    return root / "c"


def _corrupt(result: dict, how: str) -> object:
    if how == "list":
        return []
    if how == "empty":
        return {}
    if how == "trace":
        return {**result, "trace": [["x", 1]]}
    if how == "candidates":  # past the schema check: the typed result cannot read it
        return {**result, "candidates": [{}]}
    key, value = how.split("=")
    return {**result, "best": {**result["best"], key: float(value)}}


BROKEN = [
    ("list", "holds list"),
    ("empty", "objective_unit"),
    ("trace", "trace[0]"),
    ("avg_power_w=-5", "avg_power_w=-5.0 is not physical"),
    ("tmax_worst_s=5000", "tmax_worst_s=5000.0 is not physical"),
    ("coverage_min=1.5", "coverage_min=1.5"),
    ("avg_power_w=nan", "avg_power_w=nan"),
    ("candidates", "is not a solver's result (KeyError"),
]


@pytest.mark.parametrize(
    "which,how,needle",
    [*(("jobs/P1/random/s0", h, n) for h, n in BROKEN), ("truth/P1", *BROKEN[0]), ("truth/P1", *BROKEN[3])],
)
def test_only_assemble_refuses_a_copied_in_result_that_fails_the_checks(
    comparison, tmp_path, which, how, needle, inproc
):
    out = tmp_path / "c"
    shutil.copytree(comparison, out)
    for f in ("COMPARE.md", "compare.json", "convergence_P1.png"):
        (out / f).unlink()
    path = out / which / "result.json"
    path.write_text(json.dumps(_corrupt(json.loads(path.read_text()), how)))
    before = files(out)
    code, err = inproc("uavrl.compare.__main__", "only_assemble=true", f"compare.dir={out}")
    refused((code, err), "compare", f"job folder {out / which}: result.json")
    assert needle in err
    assert files(out) == before  # nothing written


def test_only_assemble_of_the_untouched_results_passes(comparison, tmp_path, inproc):
    out = tmp_path / "c"
    shutil.copytree(comparison, out)
    code, err = inproc("uavrl.compare.__main__", "only_assemble=true", f"compare.dir={out}")
    assert code == 0, err[-2000:]
    assert result_fault(strict(out / "truth" / "P1" / "result.json"), TAU, FLOOR) is None
    # no number -52 (a negative reading) in the report; a folder such as pytest-52 is no number
    assert re.search(r"(?<![\w./-])-52(?!\w)", (out / "COMPARE.md").read_text()) is None


# ---- hints and refusals before writing ----------------------------------------------------------
def test_compare_refuses_resume_of_a_job_writing_nothing(tmp_path):
    p = uavrl("compare", f"resume={tmp_path / 'some_job'}", cwd=tmp_path)
    refused(p, "compare", "uavrl.compare continues its own jobs")
    assert files(tmp_path) == set()


def test_compare_refuses_a_budget_the_whole_comparison_cannot_spend(tmp_path):
    """Each of the 16 jobs alone fits in limits.hours, all 16 together do not."""
    args = ["compare=quick", "compare.cases=[P1]", f"compare.dir={tmp_path / 'c'}"]
    p = uavrl("compare", *args, "compare.budget=1000000000", "limits.hours=10", cwd=tmp_path)
    refused(p, "compare", "the whole comparison (16 solver jobs of compare.budget=1000000000 evaluations)")
    fit = int(re.search(r"compare.budget <= (\d+)", p.stderr).group(1))
    # fit > budget / 16: one job alone fits (its own check passes); fit < budget: all of them do not
    assert "limits.hours allows 10 h" in p.stderr and 1e9 / 16 < fit < 1e9
    assert files(tmp_path) == set()


@pytest.mark.slow
def test_an_interrupted_comparison_prints_a_command_that_continues_it(tmp_path):
    proc, marker = start("compare", *TINY, f"compare.dir={tmp_path / 'c'}", cwd=tmp_path, pause="created", tmp=tmp_path)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err[-3000:]
    hint = err.strip().splitlines()[-1].split("continue with: ", 1)[1]
    assert "resume=" not in hint
    argv = shlex.split(hint)
    assert argv[:3] == ["python", "-m", "uavrl.compare"]
    p = subprocess.run([sys.executable, *argv[1:]], cwd=tmp_path, capture_output=True, text=True, env=ENV, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    assert (tmp_path / "c" / "COMPARE.md").is_file()


def test_reproduce_refuses_resume_in_its_override_lists_writing_nothing(tmp_path):
    p = uavrl(
        "reproduce",
        "reproduce=quick",
        'reproduce.physics=["resume=elsewhere"]',
        f"reproduce.dir={tmp_path / 'rep'}",
        cwd=tmp_path,
    )
    refused(p, "reproduce", "reproduce.physics: 'resume=elsewhere'")
    assert files(tmp_path) == set()


def test_a_sweep_re_run_under_other_physics_is_refused_before_any_job_runs(tmp_path, inproc):
    """``resume=auto`` over a finished job of other physics: the sweep's validation (and so the
    reproduction's up-front check, which runs it for every phase) refuses it, before anything runs."""
    small = ["resume=auto", "coverage.grid_n=11", "coverage.dt=5", "max_plots=0"]
    code, err = inproc("uavrl.evaluate", *small, f"hydra.run.dir={tmp_path / 'sw' / 'spiral'}")
    assert code == 0, err
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "sw").rglob("*")}
    sweep = ["-m", *small, f"hydra.sweep.dir={tmp_path / 'sw'}", "hydra.sweep.subdir=${curve.name}", "--validate-only"]
    code, err = inproc("uavrl.evaluate", *sweep)
    assert code == 0 and "1 job(s) valid" in err, err  # the same physics: resume=auto continues it
    code, err = inproc("uavrl.evaluate", *sweep, "scenario.H=200")
    refused((code, err), "evaluate", "sweep job 0 of 1 ((defaults)): hydra.sweep.dir=")
    assert "holds another experiment's run" in err
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "sw").rglob("*")} == before


def test_paper_check_refuses_a_power_step_that_cannot_fit_writing_nothing(tmp_path):
    p = uavrl("paper_check", "energy_dts=[1e-9]", f"hydra.run.dir={tmp_path / 'a'}", cwd=tmp_path)
    refused(p, "paper_check", "every step of energy_dts >=")
    assert files(tmp_path) == set()


# ---- the installed wheel -------------------------------------------------------------------------
@pytest.mark.slow
def test_the_installed_wheel_runs_the_quick_bench(tmp_path):
    from test_install import install_wheel

    py, env, work = install_wheel(tmp_path)
    p = subprocess.run(
        [
            str(py),
            "-m",
            "uavrl.bench",
            "--quick",
            "--backends",
            "native",
            "--updates",
            "none",
            "--out",
            str(work / "bench"),
        ],
        cwd=work,
        capture_output=True,
        text=True,
        env=env,
        timeout=1200,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    rows = strict(work / "bench" / "bench.json")["results"]
    assert rows and all(r["reference_evals_per_s"] > 0 for r in rows)


# ---- the disk estimate --------------------------------------------------------------------------
def test_mlp_parameters_counts_what_torch_builds():
    from torch import nn

    from uavrl.shell.resources import mlp_parameters

    sizes = [4, 256, 128, 1]
    net = nn.Sequential(*(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:])))
    assert mlp_parameters(sizes[0], tuple(sizes[1:-1]), sizes[-1]) == sum(p.numel() for p in net.parameters())


TRAIN_TINY = TRAIN  # the tiny training every test of a training run uses (tests/helpers.py)


SMALL = ["env.grid_n=11", "env.dt=10", "coverage.grid_n=11", "coverage.dt=10"]
TINY_RUNS = {  # entry -> (arguments of a tiny run, the module whose ``outputs`` estimates it)
    "optimize": ([*SMALL, "optimizer=random", "budget=24", "validate=3"], "uavrl.solvers.baseline"),
    "scan": (
        [*SMALL, "scan.n=5", "scan.refine=none", "scan.validate=3", "scan.refine_top=1", "scan.polish_top=0"],
        "uavrl.solvers.ground_truth",
    ),
    "frontier": (["coverage.grid_n=11", "coverage.dt=10", "pareto.n=6"], "uavrl.frontier"),
    "paper_check": (
        ["coverage.grid_n=11", "coverage.dt=10", "energy_dts=[4.0,10.0]", "windows=[steady]"],
        "uavrl.paper_check",
    ),
}


@pytest.mark.parametrize(
    "entry,args",
    [
        ("train", TRAIN_TINY),
        ("evaluate", ["coverage.grid_n=11", "coverage.dt=10"]),
        *((e, a) for e, (a, _) in TINY_RUNS.items()),
    ],
)
def test_a_disk_limit_is_refused_before_the_run_folder_exists(tmp_path, inproc, entry, args):
    run = tmp_path / "run"
    code, err = inproc(f"uavrl.{entry}", *args, f"hydra.run.dir={run}", "limits.disk_gib=0.0001")  # 107 kB
    refused((code, err), entry, "(limits.disk_gib)")
    assert files(tmp_path) == set()


PLAN_TINY = [
    "plan.uavs=[3]",
    "plan.requirements=[0.1]",
    "plan.channels=[0]",
    "plan.caps=[0]",
    "pareto.n=5",
    "env.grid_n=11",
    "env.dt=5",
    "coverage.grid_n=21",
    "coverage.dt=2",
]


@pytest.mark.parametrize(
    "entry,args,validate_only",
    [
        ("plan", [*PLAN_TINY, "plan.dir={out}"], True),
        ("plan", [*PLAN_TINY, "plan.dir={out}"], False),
        ("compare", [*TINY, "compare.dir={out}"], True),
        ("compare", [*TINY, "compare.dir={out}"], False),
        ("optimize", [*TINY_RUNS["optimize"][0], "hydra.run.dir={out}"], True),
    ],
)
def test_a_disk_limit_is_part_of_the_validation_of_every_job(tmp_path, inproc, entry, args, validate_only):
    """limits.disk_gib is checked when each job is validated (app.check_writes), so --validate-only
    refuses too, and a plan or a comparison refuses before its folder, comparison.json, truth/ or a
    cell's folder and Hydra's multirun.yaml exist (the check ran only as each job started)."""
    module = f"uavrl.{entry}.__main__" if entry in ("plan", "compare") else f"uavrl.{entry}"
    code, err = inproc(
        module,
        *(a.format(out=tmp_path / "out") for a in args),
        "limits.disk_gib=1e-9",
        *(["--validate-only"] if validate_only else []),
    )
    refused((code, err), entry, "(limits.disk_gib)")
    assert files(tmp_path) == set()


def test_the_training_estimate_covers_what_a_run_writes(tmp_path, inproc):
    """A finished tiny training run: the estimate bounds every byte it wrote (the checkpoint alone
    within 10 % of its own estimate, so a slipped term shows)."""
    from uavrl.configuration.config import compose
    from uavrl.shell.resources import checkpoint_bytes
    from uavrl.solvers import training

    run = tmp_path / "run"
    code, err = inproc("uavrl.train", *TRAIN_TINY, f"hydra.run.dir={run}")
    assert code == 0, err[-2000:]
    plan = training.prepare(compose("train", TRAIN_TINY))
    written = sum(p.stat().st_size for p in run.rglob("*") if p.is_file())
    assert written <= training.outputs(plan).bytes
    ckpt = (run / "checkpoints" / "last.pt").stat().st_size
    frames = min(plan.agent.buffer_size, plan.total_frames)
    estimate = checkpoint_bytes(2, plan.agent.hidden, frames, training.frame_bytes(2, len(plan.problem.score_keys) + 1))
    assert ckpt <= estimate <= 1.1 * ckpt


@pytest.mark.parametrize("entry", sorted(TINY_RUNS))
def test_the_disk_estimate_covers_what_a_run_writes(tmp_path, inproc, entry):
    """A finished tiny run of each entry point: its estimate (``Entry.writes``) bounds every byte it
    wrote, figures and arrays included, and is not off by more than the fixed allowances (run files
    256 KiB, figures 1 MiB each) plus a factor of 8 on the rest, so a dropped term shows."""
    import importlib

    from uavrl.configuration.config import compose

    args, module = TINY_RUNS[entry]
    run = tmp_path / "run"
    code, err = inproc(f"uavrl.{entry}", *args, f"hydra.run.dir={run}")
    assert code == 0, err[-2000:]
    mod = importlib.import_module(module)
    plan = importlib.import_module(f"uavrl.{entry}").prepare(compose(entry, args))
    written = sum(p.stat().st_size for p in run.rglob("*") if p.is_file())
    estimate = mod.outputs(plan).bytes
    assert written <= estimate, (written, estimate)
    figures = len(list(run.rglob("*.png")))
    assert estimate <= 8 * written + 256 * 1024 + figures * 1024**2, (written, estimate)


@pytest.mark.parametrize(
    "argv",
    [[], ["compare=quick", "compare.cases=[P1,P3b]", "compare.dir=/a b/c"], ["curve.tau=900", "compare.solvers=[td3]"]],
)
def test_the_continue_command_is_the_same_command(argv):
    from uavrl.compare.folder import continue_command

    words = shlex.split(continue_command(argv))
    assert words[:3] == ["python", "-m", "uavrl.compare"] and words[3:] == argv


@pytest.mark.parametrize(
    "name, folder, preset", [("default", "runs/compare", []), ("free", "/a b/c", ["compare=free"])]
)
def test_the_report_regenerates_from_its_own_preset_and_folder(name, folder, preset):
    # COMPARE.md's regenerate command names the preset and the folder it was assembled from: the
    # default compare.dir of another preset is not where a quick or free comparison lives
    from uavrl.compare.folder import assemble_command

    words = shlex.split(assemble_command({"name": name, "dir": folder}))
    assert words == ["python", "-m", "uavrl.compare", *preset, f"compare.dir={folder}", "only_assemble=true"]


def test_the_tau_front_table_reads_the_fronts_ends(tmp_path, inproc):
    """REPORT.md's row of a front with tau searched: its size, the cheapest end (the last point) and
    the least worst T_max (the first), from a front.json built by hand (a front is sorted by T_max)."""
    import json as _json

    rep = tmp_path / "rep"
    folder = rep / "jobs" / "front" / "spiral_tau_nsga2"
    folder.mkdir(parents=True)
    front = [
        {"k": 0.5, "zeta": 1.0, "tau": 900.0, "tmax_worst_s": 0.2, "avg_power_w": 141.3},
        {"k": 0.6, "zeta": 2.0, "tau": 950.0, "tmax_worst_s": 60.0, "avg_power_w": 104.0},
        {"k": 0.7, "zeta": 3.0, "tau": 4000.0, "tmax_worst_s": 135.5, "avg_power_w": 100.3},
    ]
    (folder / "front.json").write_text(
        _json.dumps({"front": front, "evaluations": 2000, "searched": ["k", "zeta", "tau"]})
    )
    code, err = inproc(
        "uavrl.reproduce.__main__",
        "reproduce=quick",
        "reproduce.phases=[front_tau_spiral]",
        f"reproduce.dir={rep}",
        "only_assemble=true",
    )
    assert code == 0, err[-3000:]
    md, model = _report(rep)
    assert "| spiral | 2000 | 3 | 100.3 | 135.5 | 0.2 | 141.3 |" in md
    assert "jobs/front/oval_tau_nsga2" in model["missing"] and "jobs/front/spiral_tau_nsga2" not in model["missing"]


def test_an_interrupted_comparison_says_what_it_kept(tmp_path):
    """SIGINT once the comparison validated its jobs: one line and 130; with no comparison in the
    folder yet "nothing was written" (and nothing is); once its jobs have started (the record written,
    a phase validated) "finished jobs are kept" with the command that continues it."""
    out = tmp_path / "c"
    proc, _ = start("compare", *TINY, f"compare.dir={out}", cwd=tmp_path, pause="study-validated", tmp=tmp_path)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == (
        "uavrl.compare: interrupted by signal 2; nothing was written"
    ), err[-2000:]
    assert not out.exists()
    proc, _ = start("compare", *TINY, f"compare.dir={out}", cwd=tmp_path, pause="sweep-validated", tmp=tmp_path)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    last = err.strip().splitlines()[-1]
    assert proc.returncode == 130 and last.startswith(
        "uavrl.compare: interrupted by signal 2; finished jobs are kept: continue with: python -m uavrl.compare "
    ), err[-2000:]
    assert f"compare.dir={out}" in last and (out / "comparison.json").is_file()
