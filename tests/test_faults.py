"""Fault injection: the real entry points as subprocesses, under hostile-but-fair inputs and faults.

Every case asserts the exit status, that stderr is one line (for refusals) with no traceback, and
what is and is not on disk afterwards. Categories: run folders (existing, unwritable, concurrent),
resume (allowed and forbidden overrides, corrupt checkpoints, missing config), interrupts at fixed
moments (SIGINT and SIGKILL, through the ``UAVRL_PAUSE_AT`` hook), resources, non-finite results,
malformed input and config syntax, sweeps.
"""

from __future__ import annotations

import json
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import ENV, EVAL, TRAIN, entry_process, files, refused, start, strict, uavrl


# ---- run folders ---------------------------------------------------------------------------------
def test_new_training_refuses_a_folder_holding_a_run(tmp_path):
    run = tmp_path / "X"
    assert uavrl("train", *TRAIN, f"hydra.run.dir={run}", cwd=tmp_path).returncode == 0
    before = {f: (run / f).read_bytes() for f in ("config.yaml", "result.json", "checkpoints/last.pt")}
    p = uavrl("train", *TRAIN, "problem=P3a", "seed=5", f"hydra.run.dir={run}", cwd=tmp_path)
    refused(p, "train", f"hydra.run.dir='{run}' is a folder that is not empty")
    assert "resume=" in p.stderr
    assert all((run / f).read_bytes() == b for f, b in before.items())  # nothing of the first run changed
    assert strict(run / "result.json")["problem"]["name"] == "P1"


def test_new_run_refuses_a_folder_holding_other_files(tmp_path):
    run = tmp_path / "mine"
    run.mkdir()
    (run / "notes.txt").write_text("keep me")
    for entry, args in (("train", TRAIN), ("evaluate", EVAL), ("scan", ["scan.n=3", "env.grid_n=11", "env.dt=10"])):
        refused(uavrl(entry, *args, f"hydra.run.dir={run}", cwd=tmp_path), entry, "is a folder that is not empty")
    assert files(run) == {"notes.txt"} and (run / "notes.txt").read_text() == "keep me"


def test_an_empty_folder_may_be_used(tmp_path):
    run = tmp_path / "empty"
    run.mkdir()
    p = uavrl("evaluate", *EVAL, f"hydra.run.dir={run}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (run / "results.jsonl").is_file()


@pytest.mark.parametrize(
    "entry,args",
    [
        ("evaluate", EVAL),
        ("train", TRAIN),
        ("paper_check", EVAL),
        ("scan", ["scan.n=3", "env.grid_n=11", "env.dt=10", *EVAL]),
    ],
)
def test_unwritable_run_folder_is_refused_before_computing(tmp_path, entry, args):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    p = uavrl(entry, *args, f"hydra.run.dir={blocker}/run", cwd=tmp_path)
    refused(p, entry, "cannot create its parent folder")
    assert files(tmp_path) == {"a_file"}


@pytest.mark.parametrize(
    "entry,args",
    [
        ("compare", ["compare=quick", "compare.dir={blocker}/c"]),
        ("reproduce", ["reproduce=quick", "reproduce.dir={blocker}/r"]),
        ("train", ["-m", "seed=0,1", *TRAIN, "hydra.sweep.dir={blocker}/s"]),
        ("evaluate", ["-m", "coverage.grid_n=11,21", "coverage.dt=10", "hydra.sweep.dir={blocker}/s"]),
    ],
)
def test_unwritable_sweep_folder_is_refused_before_any_job(tmp_path, entry, args):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    p = uavrl(entry, *(a.format(blocker=blocker) for a in args), cwd=tmp_path)
    refused(p, entry, "a_file")
    assert files(tmp_path) == {"a_file"}


@pytest.mark.parametrize(
    "entry,args",
    [("compare", ["compare=quick", "compare.dir={d}"]), ("reproduce", ["reproduce=quick", "reproduce.dir={d}"])],
)
def test_a_folder_holding_other_files_is_refused_as_an_output_folder(tmp_path, entry, args):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    refused(uavrl(entry, *(a.format(d=mine) for a in args), cwd=tmp_path), entry, "notes.txt")
    assert files(tmp_path) == {"mine", "mine/notes.txt"}


def test_bench_refuses_an_existing_folder(tmp_path):
    (tmp_path / "x").write_text("")
    p = entry_process("bench", "--out", str(tmp_path), env=ENV, timeout=None)
    refused(p, "bench", "is a folder that is not empty")
    assert files(tmp_path) == {"x"}


def test_partial_named_neighbours_are_left_alone(tmp_path):
    run = tmp_path / "r"
    partial = tmp_path / "r.partial"
    partial.mkdir()
    (partial / "f").write_text("mine")
    assert uavrl("evaluate", *EVAL, f"hydra.run.dir={run}", cwd=tmp_path).returncode == 0
    assert (partial / "f").read_text() == "mine"


def test_default_folders_of_runs_started_together_never_collide(tmp_path):
    # same command, same second: each run gets its own folder, both finish, nothing mixes
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "uavrl.train", *TRAIN],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-2000:] for o in outs]
    runs = sorted((tmp_path / "runs" / "train").iterdir())
    assert len(runs) == 2
    for r in runs:
        res = strict(r / "result.json")
        info = strict(r / "run.json")
        assert info["status"] == "done" and res["frames"] == 128
        steps = [
            int(float(x.split(",")[0])) for x in (r / "metrics/scalars/train/objective_mean.csv").read_text().split()
        ]
        assert steps == [64, 128]  # one run's rows only


def test_one_explicit_folder_two_runs_at_once(tmp_path):
    run = tmp_path / "shared"
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "uavrl.evaluate", *EVAL, f"hydra.run.dir={run}"],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    codes = sorted(p.returncode for p in procs)
    assert codes in ([0, 0], [0, 2]), outs
    if codes == [0, 2]:
        err = next(o[1] for p, o in zip(procs, outs) if p.returncode == 2).strip().splitlines()
        assert len(err) == 1 and "is a folder that is not empty" in err[0]
    assert strict(run / "run.json")["overrides"] == EVAL
    assert len((run / "results.jsonl").read_text().splitlines()) == 1  # one run's results, not two


# ---- resume --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("finished")
    run = root / "run"
    p = uavrl("train", *TRAIN, f"hydra.run.dir={run}", cwd=root)
    assert p.returncode == 0, p.stderr
    return run


def _copy(run: Path, to: Path) -> Path:
    import shutil

    shutil.copytree(run, to)
    return to


@pytest.mark.parametrize(
    "override",
    ["train.frames_per_batch=32", "problem=P3a", "seed=3", "curve.k=0.5", "env.grid_n=21", "curve=oval", "agent=ddpg"],
)
def test_resume_refuses_overrides_that_change_the_experiment(tmp_path, finished_run, override):
    run = _copy(finished_run, tmp_path / "run")
    before = (run / "config.yaml").read_text()
    p = uavrl("train", f"resume={run}", override, cwd=tmp_path)
    refused(p, "train", f"resume: {override} cannot change on resume")  # the user's own override, named
    assert "<object" not in p.stderr and (run / "config.yaml").read_text() == before


def test_resume_checks_the_values_it_may_apply(tmp_path, finished_run):
    run = _copy(finished_run, tmp_path / "run")
    refused(uavrl("train", f"resume={run}", "coverage.dt=-1", cwd=tmp_path), "train", "coverage.dt=-1 is out of range")
    refused(uavrl("train", f"resume={run}", "coverage.grid_n=20000", cwd=tmp_path), "train", "limits.memory_gib")


def test_resume_applies_report_resolution_and_budget(tmp_path, finished_run):
    run = _copy(finished_run, tmp_path / "run")
    first = strict(run / "result.json")
    p = uavrl("train", f"resume={run}", "coverage.dt=5", "train.total_frames=192", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    res = strict(run / "result.json")
    assert res["report_resolution"]["dt_s"] == 5.0 and first["report_resolution"]["dt_s"] == 10.0
    assert res["frames"] == 192 and res["evaluations"] > first["evaluations"]
    steps = [
        int(float(x.split(",")[0])) for x in (run / "metrics/scalars/train/objective_mean.csv").read_text().split()
    ]
    assert steps == [64, 128, 192]


def test_resume_of_a_finished_unchanged_run_does_nothing(tmp_path, finished_run):
    run = _copy(finished_run, tmp_path / "run")
    before = {f: (run / f).read_bytes() for f in ("result.json", "checkpoints/last.pt")}
    p = uavrl("train", f"resume={run}", cwd=tmp_path)
    assert p.returncode == 0 and "nothing to do" in p.stderr
    assert all((run / f).read_bytes() == b for f, b in before.items())


@pytest.mark.parametrize("content", [b"", b"garbage, not a checkpoint", "truncate"])
def test_corrupt_checkpoint_is_one_line(tmp_path, finished_run, content):
    run = _copy(finished_run, tmp_path / "run")
    ckpt = run / "checkpoints" / "last.pt"
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2] if content == "truncate" else content)
    p = uavrl("train", f"resume={run}", "train.total_frames=192", cwd=tmp_path)
    refused(p, "train", "checkpoints/last.pt of")
    assert "unreadable" in p.stderr and "delete it" in p.stderr


@pytest.mark.parametrize(
    "damage,needle",
    [("config.yaml", "config.yaml is missing"), ("run.json", "run.json is missing"), ("nothing", "no such folder")],
)
def test_resume_of_something_that_is_not_a_run(tmp_path, finished_run, damage, needle):
    run = _copy(finished_run, tmp_path / "run")
    if damage == "nothing":
        run = tmp_path / "missing"
    else:
        (run / damage).unlink()
    refused(uavrl("train", f"resume={run}", cwd=tmp_path), "train", needle)


def test_resume_of_another_entry_points_run(tmp_path, finished_run):
    run = _copy(finished_run, tmp_path / "run")
    refused(
        uavrl("evaluate", f"resume={run}", cwd=tmp_path), "evaluate", "is a run of uavrl.train, not of uavrl.evaluate"
    )


def test_resume_of_a_run_in_use(tmp_path):
    run = tmp_path / "run"
    proc, _ = start(
        "train",
        *TRAIN,
        "train.total_frames=1280",
        f"hydra.run.dir={run}",
        cwd=tmp_path,
        pause="iteration",
        tmp=tmp_path,
    )
    try:
        refused(uavrl("train", f"resume={run}", cwd=tmp_path), "train", "in use by another running process")
    finally:
        proc.kill()
        proc.communicate()


# ---- interrupts at fixed moments -----------------------------------------------------------------
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_interrupt_after_validation_leaves_nothing(tmp_path, sig):
    run = tmp_path / "run"
    proc, marker = start("train", *TRAIN, f"hydra.run.dir={run}", cwd=tmp_path, pause="validated", tmp=tmp_path)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == (130 if sig == signal.SIGINT else -9)
    if sig == signal.SIGINT:
        assert err.strip().splitlines()[-1] == "uavrl.train: interrupted by signal 2; nothing was written"
    assert not run.exists() and files(tmp_path) == {marker.name}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_interrupt_right_after_the_folder_exists_leaves_a_resumable_run(tmp_path, sig):
    run = tmp_path / "run"
    proc, _ = start("train", *TRAIN, f"hydra.run.dir={run}", cwd=tmp_path, pause="created", tmp=tmp_path)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    argv = ["python", "-m", "uavrl.train", f"resume={run}"]
    if sig == signal.SIGINT:  # the printed hint is the command that continues it
        assert proc.returncode == 130 and "Traceback" not in err
        argv = shlex.split(err.strip().splitlines()[-1].split("continue with: ", 1)[1])
        assert argv[:3] == ["python", "-m", "uavrl.train"]
    assert {"config.yaml", "run.json"} <= files(run)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary folder left
    p = uavrl("train", *argv[3:], cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert strict(run / "result.json")["frames"] == 128


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_training_interrupted_mid_run_resumes(tmp_path, sig):
    run = tmp_path / "run"
    args = [*TRAIN, "train.total_frames=640", "train.checkpoint_every=1", f"hydra.run.dir={run}"]
    proc, _ = start("train", *args, cwd=tmp_path, pause="iteration", tmp=tmp_path)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and "Traceback" not in err
        assert (run / "checkpoints/last.pt").is_file()
    assert strict(run / "run.json")["status"] in ("interrupted", "running")
    p = uavrl("train", f"resume={run}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    res = strict(run / "result.json")
    assert res["frames"] == 640
    steps = [
        int(float(x.split(",")[0])) for x in (run / "metrics/scalars/train/objective_mean.csv").read_text().split()
    ]
    assert steps == list(range(64, 641, 64))  # every batch logged once: none lost, none repeated


def test_stopped_evaluation_keeps_what_it_computed(tmp_path):
    csv = tmp_path / "d.csv"
    csv.write_text("k,zeta\n" + "".join(f"{0.5 + 0.01 * i},{i}\n" for i in range(12)))
    run = tmp_path / "run"
    proc, _ = start(
        "evaluate",
        f"designs={csv}",
        "batch=4",
        *EVAL,
        f"hydra.run.dir={run}",
        cwd=tmp_path,
        pause="batch",
        tmp=tmp_path,
    )
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err
    kept = (run / "results.jsonl").read_text().splitlines()
    assert len(kept) == 4  # the first batch, whole
    p = uavrl("evaluate", f"resume={run}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    rows = [json.loads(x) for x in (run / "results.jsonl").read_text().splitlines()]
    assert [r["zeta"] for r in rows] == [float(i) for i in range(12)] and rows[:4] == [json.loads(x) for x in kept]


# ---- resources -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "entry,args,needle",
    [
        ("evaluate", ["coverage.grid_n=20000"], "use coverage.grid_n <="),
        ("evaluate", ["coverage.dt=1e-5"], "use coverage.dt >="),
        ("evaluate", ["energy.dt=1e-7"], "use energy.dt >="),
        ("evaluate", ["curve.tau=1e9"], "or curve.tau <="),
        ("evaluate", ["limits.memory_gib=0.05"], "limits.memory_gib allows"),
        ("train", ["train.frames_per_batch=100000"], "exceeds train.total_frames=20032"),
        ("train", ["agent.buffer_size=1e9"], "agent.buffer_size=1e+09: Value"),
        ("train", ["agent.buffer_size=1000000000"], "agent.buffer_size=1000000000 is out of range"),
        ("train", ["train.total_frames=10000000000", "env.grid_n=101", "env.dt=0.1"], "limits.hours"),
        ("scan", ["scan.n=100000"], "use scan.n <="),
        ("scan", ["env.grid_n=100000"], "use env.grid_n <="),  # the training resolution's own key
        ("optimize", ["env.dt=0.00001"], "use env.dt >="),
        ("scan", ["scan.polish_top=1000", "scan.zoom_n=1001"], "lower scan.polish_top"),
        ("train", ["agent.batch_size=1000000"], "no gradient update could run"),
    ],
)
def test_requests_the_machine_cannot_hold_are_refused(tmp_path, entry, args, needle):
    p = uavrl(entry, *args, cwd=tmp_path)
    refused(p, entry, needle)
    assert files(tmp_path) == set()


# ---- no silent garbage ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args,needle",
    [
        (["curve.k=1e-300"], "not a finite number"),
        (["curve.zeta=1e300"], "not a finite number"),
        (["scenario.rho=1e-300"], "scenario.rho=1e-300 is out of range"),
        (["scenario.rho=1e300"], "scenario.rho=1e+300 is out of range"),
        (["energy.dt=2000"], "energy.dt=2000 is out of range: allowed > 0 and <= 1000"),
        (["coverage.dt=2000"], "coverage.dt=2000 is out of range"),
    ],
)
def test_non_finite_or_impossible_results_are_refused(tmp_path, args, needle):
    p = uavrl("evaluate", *EVAL, *args, cwd=tmp_path)
    refused(p, "evaluate", needle)
    assert files(tmp_path) == set()


@pytest.mark.parametrize(
    "args,needle",
    [
        (
            ["train.total_frames=20000"],
            "train.total_frames=20000 is not a multiple of train.frames_per_batch=64 "
            "(the collector gathers whole batches): use train.total_frames=20032 or 19968",
        ),
        (["train.total_frames=100", "train.frames_per_batch=128"], "exceeds train.total_frames=100"),
        (["train.total_frames=100", "train.frames_per_batch=64"], "use train.total_frames=128 or 64"),
    ],
)
def test_frames_that_are_not_whole_batches_are_refused_naming_the_nearest(tmp_path, args, needle):
    """TorchRL's collector would gather up to the next whole batch, past train.total_frames."""
    p = uavrl("train", *args, cwd=tmp_path)
    refused(p, "train", needle)
    assert files(tmp_path) == set()


def test_coarse_time_step_never_reports_outage_longer_than_the_window(tmp_path):
    p = uavrl("evaluate", "coverage.dt=600", "coverage.grid_n=11", "hydra.run.dir=r", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    row = json.loads(p.stdout.strip().splitlines()[-1], parse_constant=lambda x: 1 / 0)
    assert 0 <= row["tmax_worst_s"] <= 1000.0
    strict(tmp_path / "r" / "run.json")


# ---- malformed input and config syntax -----------------------------------------------------------
@pytest.mark.parametrize(
    "entry,args,needle",
    [
        ("evaluate", ["scenario.gamma0_db=1e6"], "scenario.gamma0_db=1e+06 is out of range"),
        ("evaluate", ["scenario.gamma_db=-1e6"], "scenario.gamma_db=-1e+06 is out of range"),
        ("evaluate", ["coverage.grid_n=2"], "coverage.grid_n=2 is out of range"),
        (
            "evaluate",
            ["coverage.grid_n=1e2"],
            "coverage.grid_n=100: Value '100.0' of type 'float' could not be converted",
        ),
        ("evaluate", ["curve.box.k=[0.3]"], "curve.box.k=[0.3]: allowed [low, high]"),
        ("evaluate", ["~curve.k"], "curve.k cannot be deleted"),
        ("evaluate", ["curve.k=${oops}"], "curve.k='${oops}': Interpolation key 'oops' not found"),
        ("evaluate", ["curve.k=[1,"], "cannot parse override 'curve.k=[1,'"),
        ("evaluate", ["+foo=1"], "unknown config key 'foo'"),
        (
            "evaluate",
            ["curve.kk=1"],
            "unknown config key 'curve.kk': allowed T, box, k, name, per_uav, search, tau, theta, wrap, zeta",
        ),
        ("evaluate", ["device=gpu"], "device='gpu' is not a known option"),
        ("evaluate", ["designs=/no/such.csv"], "designs='/no/such.csv': no such file"),
        ("train", ["env.grid_n=4e1"], "env.grid_n=40: Value '40.0' of type 'float' could not be converted"),
        ("train", ["env.grid_n=2"], "env.grid_n=2 is out of range"),
        ("train", ["env.batch_size=0"], "env.batch_size=0 is out of range"),
        ("train", ["agent.hidden=abc"], "agent.hidden='abc': Invalid value assigned"),
        ("train", ["agent.hidden=[0]"], "agent.hidden=[0]: allowed a non-empty list of integers"),
        ("train", ["agent.policy_delay=0"], "agent.policy_delay=0 is out of range"),
        ("train", ["env.batch_size=3"], "must be a multiple of env.batch_size=3"),
        ("train", ["resume=a,b"], "resume="),
        ("paper_check", ["coverage.dt=0"], "coverage.dt=0 is out of range"),
        ("paper_check", ["energy_dts=[]"], "energy_dts=[]"),
        ("scan", ["scan.refine=fancy"], "scan.refine='fancy' is not a known option: allowed zoom, local, none"),
        ("scan", ["scan.refine_top=40"], "exceeds scan.validate"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, entry, args, needle):
    p = uavrl(entry, *args, cwd=tmp_path)
    refused(p, entry, needle)
    assert files(tmp_path) == set()


@pytest.mark.parametrize(
    "payload,needle",
    [
        ("k,zeta\n1,2\n".encode("utf-16"), None),  # UTF-16 with its byte-order mark: read as such
        (b"\xef\xbb\xbfk,zeta\n1,2\n", None),  # UTF-8 with a byte-order mark (spreadsheets): read as such
        (b"\xff\xfe\x00garbage\xc3", "is not UTF-8 or UTF-16 text"),
        (b"k,zeta\n\x80\x81,2\n", "is not UTF-8 or UTF-16 text"),
        ("\ufeffk,zeda\n1,2\n".encode(), "has columns k,zeda: allowed k,zeta"),
    ],
)
def test_designs_file_encodings(tmp_path, payload, needle):
    csv = tmp_path / "d.csv"
    csv.write_bytes(payload)
    p = uavrl("evaluate", f"designs={csv}", *EVAL, "hydra.run.dir=r", cwd=tmp_path)
    if needle is None:
        assert p.returncode == 0, p.stderr
        assert json.loads(p.stdout.strip().splitlines()[-1])["k"] == 1.0
    else:
        refused(p, "evaluate", needle)
        assert "\ufeff" not in p.stderr and not (tmp_path / "r").exists()


# ---- sweeps --------------------------------------------------------------------------------------
def test_a_bad_combination_in_a_sweep_is_found_before_any_job_runs(tmp_path):
    p = uavrl("train", "-m", "env.batch_size=16,64", "train.frames_per_batch=32,64", *TRAIN[4:], cwd=tmp_path)
    refused(p, "train", "sweep job 2 of 4 (env.batch_size=64 train.frames_per_batch=32)")
    assert files(tmp_path) == set()


def test_hydra_sweep_syntax_is_accepted(tmp_path):
    p = uavrl("evaluate", "-m", "curve.k=range(0.5,0.7,0.1)", *EVAL, "hydra.sweep.dir=sw", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    jobs = sorted(d for d in (tmp_path / "sw").iterdir() if d.is_dir())
    assert len(jobs) == 2 and all(strict(j / "run.json")["status"] == "done" for j in jobs)


def test_checkpoint_holds_only_the_filled_buffer(tmp_path):
    run = tmp_path / "run"
    p = uavrl("train", *TRAIN, "train.total_frames=512", f"hydra.run.dir={run}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (run / "checkpoints/last.pt").stat().st_size < 5 * 2**20  # was 141 MB with the empty 1e6 slots
