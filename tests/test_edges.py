"""The one-line promise at the edges of the command line: run-folder names that cannot resolve,
launcher settings, Hydra's own flags, ``-m`` anywhere, sweep folders that collide, memory
suggestions that must fit, plugins that exit at import or place UAVs at NaN.

Like tests/test_faults.py, the entry points run as subprocesses and every refusal is exit 2, one
stderr line naming the key, nothing written; the memory suggestions are checked in-process against
the entry point's own validation (the same estimate), which is what a user re-running would meet.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
from pathlib import Path

import pytest
import torch
from helpers import EVAL, files, refused, uavrl

from uavrl.configuration.config import compose
from uavrl.core.errors import ConfigError

PLUGINS = Path(__file__).parent / "plugins"
WOBBLE = [f"hydra.searchpath=[file://{PLUGINS / 'conf'}]", "curve=wobble"]


# ---- run-folder names that cannot resolve --------------------------------------------------------
@pytest.mark.parametrize(
    "entry,args,needle",
    [
        ("train", ["~seed"], "~seed: seed cannot be deleted"),
        ("evaluate", ["~curve"], "~curve: curve cannot be deleted"),
        ("scan", ["~problem"], "~problem: problem cannot be deleted"),
        ("train", ["resume=R", "~seed"], "~seed: seed cannot be deleted"),
        ("evaluate", ["hydra.run.dir=${nope}", *EVAL], "hydra.run.dir='${nope}': Interpolation key 'nope' not found"),
        ("evaluate", ["--validate-only", "hydra.run.dir=${nope}"], "hydra.run.dir='${nope}'"),
        (
            "evaluate",
            ["-m", "hydra.sweep.dir=${nope}", "coverage.grid_n=11,21", "coverage.dt=10"],
            "hydra.sweep.dir='${nope}': Interpolation key 'nope' not found",
        ),
    ],
)
def test_a_run_folder_name_that_cannot_resolve_is_one_line(tmp_path, entry, args, needle):
    refused(uavrl(entry, *args, cwd=tmp_path), entry, needle)
    assert files(tmp_path) == set()


# ---- launcher settings ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args,needle",
    [
        (["hydra/launcher=joblib", "hydra.launcher.n_jobs=0"], "hydra.launcher.n_jobs=0 has no meaning"),
        (
            ["hydra/launcher=joblib", "hydra.launcher.timeout=-1"],
            "hydra.launcher.timeout=-1 is out of range: allowed > 0",
        ),
        (
            ["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=-5"],
            "hydra.launcher.timeout_min=-5 is out of range: allowed > 0",
        ),
        (
            ["hydra/launcher=submitit_local", "hydra.launcher.nodes=0"],
            "hydra.launcher.nodes=0 is out of range: allowed >= 1",
        ),
    ],
)
def test_launcher_settings_are_checked_with_the_jobs(tmp_path, args, needle):
    p = uavrl("evaluate", "-m", "coverage.grid_n=11,21", "coverage.dt=10", *args, cwd=tmp_path)
    refused(p, "evaluate", f"sweep job 0 of 2 (coverage.grid_n=11): {needle}")
    assert files(tmp_path) == set()


def test_launcher_settings_in_range_pass():
    from uavrl.shell.launchers import check_launcher

    for launcher, n_jobs in (("joblib", -1), ("joblib", 1)):
        cfg = compose(
            "evaluate",
            [f"hydra/launcher={launcher}", f"hydra.launcher.n_jobs={n_jobs}", "hydra.launcher.timeout=0.5"],
            return_hydra_config=True,
        )
        check_launcher(cfg.hydra.launcher)
    cfg = compose(
        "evaluate",
        [
            "hydra/launcher=submitit_local",
            "hydra.launcher.timeout_min=1",
            "hydra.launcher.nodes=1",
            "hydra.launcher.gpus_per_node=0",
        ],
        return_hydra_config=True,
    )
    check_launcher(cfg.hydra.launcher)
    for launcher, key, edge in (
        ("joblib", "timeout", 0),
        ("submitit_local", "timeout_min", 0),
        ("submitit_slurm", "mem_gb", 0),
        ("submitit_local", "gpus_per_node", -1),
        ("submitit_slurm", "tasks_per_node", 0),
    ):
        cfg = compose(
            "evaluate", [f"hydra/launcher={launcher}", f"hydra.launcher.{key}={edge}"], return_hydra_config=True
        )
        with pytest.raises(ConfigError, match=f"hydra.launcher.{key}={edge} is out of range"):
            check_launcher(cfg.hydra.launcher)


# ---- Hydra's own flags ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args,needle",
    [
        (["--cfg", "job", "coverage.grid_n=abc"], "coverage.grid_n='abc'"),
        (["--experimental-rerun", "/missing"], "--experimental-rerun /missing: uavrl runs keep no Hydra pickle"),
        (["-cd", "/missing"], "-cd '/missing' is not a folder"),
        (
            ["--config-name", "train"],
            "--config-name train: python -m uavrl.evaluate composes its own config 'evaluate'",
        ),
        (["--config-dir"], "--config-dir needs a value"),
    ],
)
def test_hydra_flags_that_cannot_work_are_one_line(tmp_path, args, needle):
    refused(uavrl("evaluate", *args, cwd=tmp_path), "evaluate", needle)
    assert files(tmp_path) == set()


def test_hydra_flags_that_can_work_still_do(tmp_path):
    (tmp_path / "extra").mkdir()
    p = uavrl(
        "evaluate",
        "coverage.grid_n=21",
        "--cfg",
        "job",
        "-cd",
        str(tmp_path / "extra"),
        "--config-name",
        "evaluate",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert "grid_n: 21" in p.stdout  # the override after the flag's position counts
    assert files(tmp_path) == {"extra"}


def test_multirun_flag_between_and_after_overrides(tmp_path):
    bad = uavrl("evaluate", "coverage.grid_n=11,abc", "-m", "coverage.dt=10", cwd=tmp_path)
    refused(bad, "evaluate", "coverage.grid_n='abc'")
    assert files(tmp_path) == set()
    sweep = tmp_path / "s"
    p = uavrl("evaluate", "coverage.grid_n=11,21", "-m", "coverage.dt=10", f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert {(sweep / f"{i}_spiral" / "results.jsonl").is_file() for i in (0, 1)} == {True}
    assert [int(strict_line(sweep / f"{i}_spiral")["grid_points"] > 0) for i in (0, 1)] == [1, 1]


def strict_line(run: Path) -> dict:
    import json

    return json.loads((run / "results.jsonl").read_text().splitlines()[0])


# ---- sweep folders that collide ------------------------------------------------------------------
def test_sweep_jobs_sharing_a_subdir_are_refused_before_the_first(tmp_path):
    p = uavrl(
        "evaluate",
        "-m",
        "coverage.grid_n=11,21,31",
        "coverage.dt=10",
        f"hydra.sweep.dir={tmp_path / 's'}",
        "hydra.sweep.subdir=${curve.name}",
        cwd=tmp_path,
    )
    refused(p, "evaluate", "hydra.sweep.subdir: sweep jobs 0 and 1 of 3 would share the run folder 'spiral'")
    assert files(tmp_path) == set()


def test_sweep_subdirs_are_resolved_per_job():
    from uavrl.shell.app import _job_subdir

    subdirs = []
    for num, grid in enumerate((11, 21)):
        cfg = compose(
            "evaluate",
            [f"coverage.grid_n={grid}", "hydra.sweep.subdir=j${hydra.job.num}_${coverage.grid_n}"],
            return_hydra_config=True,
        )
        subdirs.append(_job_subdir(cfg, num))
    assert subdirs == ["j0_11", "j1_21"]


# ---- suggestions that must fit -------------------------------------------------------------------
SUGGESTION = re.compile(r"([\w.]+) (>=|<=) ([-+.\deE]+)")


def _prepare(entry: str, args: list[str]) -> None:
    module = __import__(f"uavrl.{entry}", fromlist=["ENTRY"])
    cfg = compose(entry, args, return_hydra_config=True)
    cfg.pop("hydra")
    module.ENTRY.prepare(cfg)


def _refusal(entry: str, args: list[str]) -> str:
    with pytest.raises(ConfigError) as e:
        _prepare(entry, args)
    return str(e.value)


@pytest.mark.parametrize(
    "entry,args,what",
    [
        ("evaluate", ["coverage.backend=torch", "limits.memory_gib=1", "coverage.grid_n=3000"], "one design needs"),
        ("train", ["limits.memory_gib=0.0628"], "at the training resolution"),
        ("train", ["env.dt=0.0001", "limits.memory_gib=0.5"], "at the training resolution"),
        # the fixed tables take most of 0.1 GiB: a margin on the whole limit alone would suggest a step
        # more than twice as long as one that fits
        ("evaluate", ["coverage.dt=0.0001", "limits.memory_gib=0.1"], "one design needs"),
        ("evaluate", ["coverage.dt=0.0001", "limits.memory_gib=0.5"], "one design needs"),
    ],
)
def test_every_suggested_value_fits_the_same_estimate(entry, args, what):
    line = _refusal(entry, args)
    assert what in line, line
    alternatives = line.split("limits.memory_gib allows", 1)[1].split(": use ", 1)[1].split(", or ")
    assert alternatives, line
    for alternative in alternatives:
        fix = SUGGESTION.findall(alternative)
        assert fix, alternative
        changed = [*args, *(f"{key}={value}" for key, _, value in fix)]
        try:
            _prepare(entry, changed)
        except ConfigError as e:  # another limit may refuse it, never this one, nor a range
            assert what not in str(e) and "out of range" not in str(e), (alternative, str(e))
        for key, op, value in fix:  # and none is absurdly coarse: half as coarse does not fit
            v = float(value)
            if key.endswith("tau") or "grid_n" in key:
                continue
            assert op == ">=" and what in _refusal(entry, [*args, f"{key}={v / 2:g}"]), alternative


def test_no_suggested_step_is_longer_than_its_window():
    line = _refusal("train", ["limits.memory_gib=0.0628"])
    steps = [float(v) for k, op, v in SUGGESTION.findall(line) if k.endswith(".dt")]
    assert steps and max(steps) <= 1000.0, line  # tau: the window and the spiral's period


def test_nothing_fits_below_the_fixed_tables_and_the_limit_that_does_is_named():
    line = _refusal("evaluate", ["limits.memory_gib=0.05"])
    need = float(re.search(r"limits.memory_gib \(>= ([\d.e+-]+)\)", line).group(1))
    _prepare("evaluate", [f"limits.memory_gib={need}"])
    assert "one design needs" in _refusal("evaluate", [f"limits.memory_gib={need * 0.98:g}"])


# ---- plugins -------------------------------------------------------------------------------------
def test_a_plugin_that_exits_at_import_is_named(tmp_path):
    (tmp_path / "quitter.py").write_text("import sys\nsys.exit(3)\n")
    p = uavrl("evaluate", *EVAL, cwd=tmp_path, env={"UAVRL_PLUGINS": "quitter", "PYTHONPATH": str(tmp_path)})
    refused(p, "evaluate", "plugin 'quitter' (UAVRL_PLUGINS / entry point uavrl.core.plugins) called sys.exit(3)")
    assert files(tmp_path) == {"quitter.py"}


NAN_PLUGIN = '''
import torch
from wobble import Wobble

def positions(self, params, t):
    """NaN for designs of radius above 3500 m; the power (from the derivatives) stays finite."""
    xy = Wobble.kinematics(self, params, t).pos
    return torch.where(params[:, None, None, :1] > 3500, torch.nan, xy)

Wobble.positions = positions
'''


def test_a_plugin_curve_with_nan_positions_is_refused(tmp_path):
    (tmp_path / "nanpos.py").write_text(NAN_PLUGIN)
    env = {"UAVRL_PLUGINS": "wobble,nanpos", "PYTHONPATH": f"{tmp_path}:{PLUGINS}"}
    p = uavrl("evaluate", *WOBBLE, "curve.radius=3600", *EVAL, cwd=tmp_path, env=env)
    refused(p, "evaluate", "design radius=3600, depth=0.3, surge=0.3, tau=1000: the UAV positions")
    assert files(tmp_path) == {"nanpos.py"}


def test_nan_positions_give_nan_maps_never_never_covered(monkeypatch, request):
    from uavrl.physics.curves import CURVES

    if "wobble" not in CURVES:  # registered for this test only: later ones (the planner's "every
        # registered family") must not find it
        request.addfinalizer(lambda: (CURVES.pop("wobble", None), sys.modules.pop("wobble", None)))
    sys.path.insert(0, str(PLUGINS))
    try:
        from wobble import Wobble
    finally:
        sys.path.remove(str(PLUGINS))
    from uavrl.physics import CoverageSpec, Scenario
    from uavrl.physics.coverage import coverage
    from uavrl.physics.evaluator import unreportable

    curve = Wobble(Scenario(), spin="ccw")
    params = torch.tensor([[3000.0, 0.3, 0.3], [3600.0, 0.3, 0.3]], dtype=torch.float64)
    good = curve.positions(params, torch.arange(100, dtype=torch.float64) * 10.0)
    monkeypatch.setattr(
        Wobble,
        "positions",
        lambda self, p, t: torch.where(p[:, None, None, :1] > 3500, torch.nan, Wobble.kinematics(self, p, t).pos),
    )
    spec = CoverageSpec(grid_n=11, dt=10.0, backend="torch")
    cov = coverage(curve, params, spec)
    assert torch.isfinite(good).all()
    assert torch.isfinite(cov.pc[0]).all() and torch.isfinite(cov.tmax[0]).all()
    assert torch.isnan(cov.pc[1]).all() and torch.isnan(cov.tmax[1]).all()
    power = torch.tensor([100.0, 100.0], dtype=torch.float64)
    assert unreportable(power, cov.pc, cov.tmax, 1000.0, Scenario().level_flight_min_power).tolist() == [False, True]
    assert not math.isnan(float(cov.tmax_worst[0]))


# ---- smaller edges -------------------------------------------------------------------------------
def test_a_glob_sweeps_the_options_not_their_schemas(tmp_path):
    from uavrl.configuration.config import expand_globs

    assert expand_globs("evaluate", ["-m", "curve=glob(*)", "coverage.dt=10"]) == [
        "-m",
        "curve=formation,fourier,oval,spiral",
        "coverage.dt=10",
    ]
    assert expand_globs("evaluate", ["curve=glob(*,exclude=oval)"]) == ["curve=formation,fourier,spiral"]
    with pytest.raises(ConfigError, match="curve=glob\\(x\\*\\): the glob matches no option of curve"):
        expand_globs("evaluate", ["curve=glob(x*)"])
    p = uavrl("evaluate", "-m", "curve=glob(*)", *EVAL, "--validate-only", cwd=tmp_path)
    assert p.returncode == 0 and p.stderr.strip() == "uavrl.evaluate: 4 job(s) valid", p.stderr


def test_an_empty_resume_is_refused_as_written(tmp_path):
    refused(uavrl("evaluate", "resume=", *EVAL, cwd=tmp_path), "evaluate", "resume='' names no run folder")
    assert files(tmp_path) == set()


def test_a_bad_bench_flag_is_one_line(tmp_path):
    p = uavrl("bench", "--min-time", "abc", cwd=tmp_path)
    assert p.returncode == 2 and p.stderr.strip() == (
        "uavrl.bench: error: argument --min-time: invalid float value: 'abc' (see python -m uavrl.bench --help)"
    ), p.stderr
    assert files(tmp_path) == set()


@pytest.mark.filterwarnings("ignore:No artists with labels:UserWarning")  # Axes.plot is replaced: no line is drawn
def test_a_path_figure_of_many_uavs_is_bounded(tmp_path, monkeypatch):
    from uavrl.reporting import plots
    from uavrl.physics import Scenario, make_curve

    curve = make_curve("spiral", Scenario(N=10_000))
    sizes = []
    real = type(curve).positions

    def counted(self, params, t):
        sizes.append(len(t))
        return real(self, params, t)

    drawn = []
    monkeypatch.setattr(type(curve), "positions", counted)
    monkeypatch.setattr(
        plots.plt.Axes, "plot", lambda self, *a, **k: drawn.append(k.get("label")) or [plots.plt.Line2D([], [])]
    )
    plots.plot_paths(tmp_path / "p.png", curve, curve.default_design().reshape(-1).numpy())
    assert sizes and 10_000 * sizes[0] <= plots.PATH_POINTS
    uavs = [x for x in drawn if x and x.startswith("UAV ")]
    assert len(uavs) == plots.MAX_PATHS and uavs[0] == "UAV 1" and uavs[-1] == "UAV 10000"
    assert "every UAV at t = 0" in drawn and (tmp_path / "p.png").is_file()


@pytest.mark.parametrize(
    "frames,iteration,evaluations,needle",
    [
        (1e9, 2, 200, "progress.frames=1000000000 > tracker.evaluations=200"),
        (201, 2, 200, "progress.frames=201 > tracker.evaluations=200"),
        (128, 129, 200, "progress.iteration=129 > progress.frames=128"),
        (-1, 0, 200, "progress.frames=-1 is not a count"),
        (1.5, 1, 200, "progress.frames=1.5 is not a count"),
        (None, 1, 200, "progress.frames=None is not a count"),
    ],
)
def test_a_checkpoint_with_impossible_progress_is_refused(tmp_path, frames, iteration, evaluations, needle):
    from uavrl.solvers.training_parts import Checkpoint

    ckpt = Checkpoint(tmp_path)
    state = {
        "algorithm": {},
        "updater": {},
        "buffer": {},
        "torch_rng": torch.zeros(1),
        "tracker": {"evaluations": evaluations},
        "progress": {"frames": frames, "iteration": iteration},
    }
    ckpt.save(state)
    with pytest.raises(ConfigError, match=re.escape(needle)):
        ckpt.load()
    state["progress"] = {"frames": 200, "iteration": 200}  # the limits themselves are possible
    ckpt.save(state)
    assert ckpt.load()["progress"]["frames"] == 200


def test_a_sweep_interrupted_while_it_validates_says_nothing_was_written(tmp_path):
    import signal

    from helpers import start

    proc, _ = start(
        "evaluate",
        "-m",
        "coverage.grid_n=11,21",
        "coverage.dt=10",
        f"hydra.sweep.dir={tmp_path / 's'}",
        cwd=tmp_path,
        pause="sweep-validated",
        tmp=tmp_path,
    )
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "uavrl.evaluate: interrupted by signal 2; nothing was written"
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("fraction", [0.15, 0.6])
def test_an_interrupt_while_starting_is_one_line(tmp_path, fraction):
    """Ctrl-C while the entry point is still starting (importing Hydra, composing, importing torch
    for the physics checks): one line, exit 130, nothing written (not a KeyboardInterrupt traceback
    from inside an import, nor a library's error). The signal is sent at a fraction of the time this
    machine takes to reach validation (a fixed delay is past start-up on a fast machine: 1 s already
    was); before the entry point's own handlers are installed the line says "while starting", after
    it (torch is imported during validation, uavrl/core/lazy.py) it is the validation's line."""
    import signal
    import subprocess
    import time

    from helpers import ENV, start

    side, work = tmp_path / "probe", tmp_path / "work"
    side.mkdir()
    work.mkdir()
    t0 = time.monotonic()
    probe, _ = start("evaluate", f"hydra.run.dir={side / 'r'}", cwd=side, pause="validated", tmp=side)
    startup = time.monotonic() - t0
    probe.kill()
    probe.communicate()
    proc = subprocess.Popen(
        [sys.executable, "-m", "uavrl.evaluate", f"hydra.run.dir={work / 'r'}"],
        cwd=work,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    time.sleep(fraction * startup)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-3000:]
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0] in (
        "uavrl.evaluate: interrupted by signal 2 while starting; nothing was written",
        "uavrl.evaluate: interrupted by signal 2; nothing was written",
    ), err[-3000:]
    assert files(work) == set()


def test_an_evaluation_resumes_with_what_the_readme_says_it_may_change(tmp_path):
    """README: a resume of ``uavrl.evaluate`` may change ``batch`` and ``max_plots`` (and the limits),
    not the report resolution its maps are at."""
    run = tmp_path / "run"
    assert uavrl("evaluate", *EVAL, "max_plots=0", f"hydra.run.dir={run}", cwd=tmp_path).returncode == 0
    refused(
        uavrl("evaluate", f"resume={run}", "coverage.dt=5", cwd=tmp_path),
        "evaluate",
        "resume: coverage.dt=5 cannot change on resume",
    )
    p = uavrl("evaluate", f"resume={run}", "batch=2", "max_plots=1", "limits.hours=2", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert list(run.rglob("*.png")), "max_plots=1 on resume draws the design's figures"


def test_an_interrupted_sweep_marks_exactly_the_jobs_it_stopped(tmp_path):
    """``app.settle_sweep`` (default suite; the joblib sweep itself is a slow test): a job left
    ``running`` whose process is gone is marked ``interrupted`` and counted; a finished one and one
    still locked by a live process are left as they are."""
    import json

    from uavrl.shell.app import settle_sweep
    from uavrl.evaluate import ENTRY
    from uavrl.shell.runs import RunFolder

    sweep = tmp_path / "sw"
    made = {}
    for name, status in (("0_a", "running"), ("1_b", "done"), ("2_c", "running")):
        made[name] = RunFolder.create(
            sweep / name, key="hydra.sweep.dir", config_yaml="{}\n", info={"entry": "evaluate"}, unique=False
        )
        made[name].update_info(status=status)
    made["2_c"].lock()  # a job whose process still runs
    try:
        n = settle_sweep(ENTRY, ["-m", *EVAL, f"hydra.sweep.dir={sweep}"], wait_s=0.3)
    finally:
        made["2_c"].unlock()
    status = {k: json.loads((sweep / k / "run.json").read_text())["status"] for k in made}
    assert n == 1 and status == {"0_a": "interrupted", "1_b": "done", "2_c": "running"}, (n, status)


def test_a_default_sweep_folder_is_resolved_once(tmp_path, monkeypatch):
    # ${now:...} in the default hydra.sweep.dir resolves anew at every composition: with the clock
    # ticking a second between compositions, the folder checked before the sweep, Hydra's and the
    # one an interrupt settles are still one (before: an empty folder beside the sweep's)
    import datetime as dt

    import hydra.core.utils as hydra_utils

    from uavrl.evaluate import main

    class Ticking(dt.datetime):
        t = dt.datetime(2026, 1, 1, 12, 0, 0)

        @classmethod
        def now(cls, tz=None):
            cls.t += dt.timedelta(seconds=1)
            return cls.t

    monkeypatch.setattr(hydra_utils, "datetime", Ticking)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("WANDB_MODE", "disabled")
    assert main(["-m", "curve.k=0.6,0.7", "coverage.grid_n=11", "coverage.dt=10", "max_plots=0"]) == 0
    sweeps = sorted((tmp_path / "runs" / "evaluate-multirun").iterdir())
    assert len(sweeps) == 1, sweeps
    runs = [json.loads(r.read_text()) for r in sweeps[0].glob("*/run.json")]
    assert len(runs) == 2 and {r["status"] for r in runs} == {"done"}
    assert "UAVRL_PINNED_SWEEP_DIR" not in os.environ  # the pin ends with the sweep
    # a folder of the user's own with the clock in it: resolved once as well
    assert (
        main(
            [
                "-m",
                "curve.k=0.6,0.7",
                "coverage.grid_n=11",
                "coverage.dt=10",
                "max_plots=0",
                "hydra.sweep.dir=mine_${now:%H-%M-%S}",
            ]
        )
        == 0
    )
    mine = sorted(tmp_path.glob("mine_*"))
    assert len(mine) == 1 and len(list(mine[0].glob("*/run.json"))) == 2, mine
