"""Hydra launchers through the real entry points: a two-job ``-m`` sweep of ``uavrl.evaluate`` on
``submitit_local``, ``joblib`` and (when the optional extra is installed) ``ray``; the
``submitit_slurm`` launcher's config rendered with ``--cfg hydra`` (no SLURM needed).

A sweep passes when it exits 0 and both job folders hold a finished run (``run.json`` status
``done``, one row in ``results.jsonl`` for its own design), computed in a process other than the
one that launched the sweep (so the launcher really ran it).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ENV = {**os.environ, "WANDB_MODE": "disabled", "PYTHONUNBUFFERED": "1"}
SWEEP = ["-m", "curve.k=0.6,0.7", "coverage.grid_n=11", "coverage.dt=10", "max_plots=0"]
SUBMITIT = "hydra_plugins.hydra_submitit_launcher.submitit_launcher"


def uavrl(entry: str, *args: str, cwd: Path, timeout: float = 300) -> tuple[subprocess.CompletedProcess, int]:
    """Run an entry point; returns the finished process and its pid."""
    proc = subprocess.Popen(
        [sys.executable, "-m", f"uavrl.{entry}", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"uavrl.{entry} {' '.join(args)} ran past {timeout} s: {err[-3000:]}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), proc.pid


def check_sweep(p: subprocess.CompletedProcess, launcher_pid: int, sweep_dir: Path) -> None:
    """Exit 0; two job folders, each a finished run of its own design, computed outside the launcher's
    process."""
    assert p.returncode == 0, p.stderr[-4000:]
    assert "uavrl.evaluate: 2 sweep job(s) validated" in p.stderr
    runs = sorted(sweep_dir.glob("*/run.json"))
    assert len(runs) == 2, sorted(x.name for x in sweep_dir.iterdir())
    ks = []
    for run in runs:
        info = json.loads(run.read_text())
        assert info["entry"] == "evaluate" and info["status"] == "done", info
        assert info["pid"] != launcher_pid, "the job ran in the launching process: the launcher was not used"
        rows = [json.loads(x) for x in (run.parent / "results.jsonl").read_text().splitlines() if x.strip()]
        assert len(rows) == 1 and rows[0]["grid_points"] > 0 and rows[0]["avg_power_w"] > 0, rows
        ks.append(rows[0]["k"])
        assert (run.parent / "maps" / "pc.npy").is_file() and (run.parent / "config.yaml").is_file()
    assert sorted(ks) == [0.6, 0.7]


@pytest.mark.slow
def test_submitit_local_two_job_sweep(tmp_path):
    sweep = tmp_path / "sw"
    p, pid = uavrl(
        "evaluate",
        *SWEEP,
        "hydra/launcher=submitit_local",
        "hydra.launcher.timeout_min=5",
        "hydra.launcher.cpus_per_task=1",
        f"hydra.sweep.dir={sweep}",
        cwd=tmp_path,
    )
    check_sweep(p, pid, sweep)
    assert list((sweep / ".submitit").glob("*/*_log.out")), "no submitit job logs"


@pytest.mark.slow
def test_joblib_two_job_sweep(tmp_path):
    sweep = tmp_path / "jl"
    p, pid = uavrl(
        "evaluate", *SWEEP, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}", cwd=tmp_path
    )
    check_sweep(p, pid, sweep)


@pytest.mark.slow
def test_an_interrupted_joblib_sweep_marks_its_jobs_and_says_how_to_continue(tmp_path):
    """SIGINT to the launching process while its jobs run in joblib's workers: one message, exit 130,
    no job left marked ``running``, and the printed way to continue (resume=auto, the same sweep
    folder) finishes both jobs."""
    import signal
    import time

    sweep = tmp_path / "jl"
    args = [*SWEEP, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}", "resume=auto"]
    marker = tmp_path / "paused"
    proc = subprocess.Popen(
        [sys.executable, "-m", "uavrl.evaluate", *args],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**ENV, "UAVRL_PAUSE_AT": "created", "UAVRL_PAUSE_FILE": str(marker)},
    )
    deadline = time.time() + 240
    while not marker.exists():  # a worker has created its job's folder and waits there
        assert proc.poll() is None and time.time() < deadline, proc.communicate()[1][-3000:]
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err[-3000:]
    last = [ln for ln in err.splitlines() if ln.strip()][-1]
    assert last.startswith(
        "uavrl.evaluate: interrupted by signal 2; the finished jobs are kept: the same command "
        f"with resume=auto and hydra.sweep.dir={sweep} continues the sweep"
    ), err[-3000:]
    statuses = [json.loads(r.read_text())["status"] for r in sweep.glob("*/run.json")]
    assert statuses and "running" not in statuses, statuses
    p, pid = uavrl("evaluate", *args, cwd=tmp_path)
    check_sweep(p, pid, sweep)


def test_ray_two_job_sweep(tmp_path):
    try:
        import hydra_plugins.hydra_ray_launcher  # noqa: F401
    except ImportError:
        pytest.skip("the optional ray extra is not installed: pip install .[ray]")
    sweep = tmp_path / "ray"
    p, pid = uavrl("evaluate", *SWEEP, "hydra/launcher=ray", f"hydra.sweep.dir={sweep}", cwd=tmp_path, timeout=600)
    check_sweep(p, pid, sweep)


def _launcher(stdout: str) -> dict:
    cfg = yaml.safe_load(stdout)
    assert isinstance(cfg, dict) and "hydra" in cfg, stdout[:2000]
    return cfg["hydra"]["launcher"]


def test_submitit_slurm_config_renders(tmp_path):
    p, _ = uavrl(
        "train",
        "hydra/launcher=submitit_slurm",
        "hydra.launcher.partition=gpu",
        "hydra.launcher.timeout_min=30",
        "--cfg",
        "hydra",
        cwd=tmp_path,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    launcher = _launcher(p.stdout)
    assert launcher["_target_"] == f"{SUBMITIT}.SlurmLauncher"
    assert launcher["partition"] == "gpu" and launcher["timeout_min"] == 30
    assert {"cpus_per_task", "gpus_per_node", "mem_gb", "nodes", "array_parallelism"} <= set(launcher)
    assert list(tmp_path.iterdir()) == []  # --cfg runs nothing


def test_submitit_slurm_config_renders_for_a_sweep(tmp_path):
    p, _ = uavrl("train", "-m", "hydra/launcher=submitit_slurm", "--cfg", "hydra", cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr[-3000:]
    assert _launcher(p.stdout)["_target_"] == f"{SUBMITIT}.SlurmLauncher"
    assert list(tmp_path.iterdir()) == []
