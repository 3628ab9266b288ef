"""Run folders that cannot be turned against their user, resumes that never mix inputs, limits that bound.

The real entry points as subprocesses (tests/helpers.py): a symbolic link where a run file
belongs is refused and the linked file is left untouched; a resume whose designs CSV changed is
refused; maps with a wrong header, dtype or shape are one line; a reported row always has its maps;
a finished run that lost its result is rebuilt; limits are finite and time estimates bound.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest
from helpers import EVAL, refused, start, strict, uavrl

from uavrl.core.errors import ConfigError
from uavrl.shell.runs import RunFolder, atomic_write, open_nofollow

DESIGNS = "k,zeta\n0.77,13.4163\n0.6,12\n0.9,14\n"


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """One finished evaluation of the three designs of :data:`DESIGNS` (each test works on a copy)."""
    root = tmp_path_factory.mktemp("finished")
    csv = root / "E.csv"
    csv.write_text(DESIGNS)
    p = uavrl("evaluate", *EVAL, f"designs={csv}", "max_plots=0", "batch=1", f"hydra.run.dir={root / 'E'}", cwd=root)
    assert p.returncode == 0, p.stderr[-2000:]
    return root


def _evaluated(tmp_path: Path, finished: Path) -> tuple[Path, Path]:
    """A copy of the finished evaluation in ``tmp_path`` (its designs CSV at the same path as recorded)."""
    run = tmp_path / "E"
    shutil.copytree(finished / "E", run)
    return run, finished / "E.csv"


def _interrupted(run: Path) -> None:
    """Mark ``run`` as stopped before it finished (what an interrupt leaves in run.json)."""
    info = strict(run / "run.json")
    (run / "run.json").write_text(json.dumps({**info, "status": "interrupted"}))


# ---- symbolic links ------------------------------------------------------------------------------
def test_run_files_are_never_opened_through_a_link(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    folder = RunFolder(tmp_path / "run")
    folder.path.mkdir()
    for rel in (".lock", "rows.jsonl"):
        os.symlink(victim, folder.file(rel))
    with pytest.raises(ConfigError, match="symbolic link"):
        folder.lock()
    with pytest.raises(ConfigError, match="symbolic link"):
        folder.append_lines("rows.jsonl", ["{}"])
    with pytest.raises(ConfigError, match="symbolic link"):
        folder.read_lines("rows.jsonl")
    os.symlink(victim, folder.file("out.json"))
    folder.write_json("out.json", {"a": 1})  # replaces the link, never writes through it
    assert not folder.file("out.json").is_symlink() and json.loads(folder.file("out.json").read_text()) == {"a": 1}
    atomic_write(folder.file(".lock"), "x")
    assert victim.read_text() == "precious\n"
    with pytest.raises(ConfigError, match="symbolic link"):
        open_nofollow(folder.file("rows.jsonl"), os.O_RDONLY)


def test_a_run_folder_that_is_a_link_is_refused_and_left_untouched(tmp_path):
    """A run folder given as a link to a folder (a new run's hydra.run.dir, resume=) is refused by
    name: a run writes and reads only the folder it made (create used to say 'a folder that is not
    empty' of an empty one; open read through the link)."""
    target = tmp_path / "elsewhere"
    target.mkdir()
    link = tmp_path / "run"
    os.symlink(target, link)
    with pytest.raises(ConfigError, match=r"run' is a symbolic link to the empty folder"):
        RunFolder.create(link, key="hydra.run.dir", config_yaml="a: 1\n", info={"entry": "evaluate"}, unique=False)
    assert list(target.iterdir()) == []
    made = RunFolder.create(link, key="hydra.run.dir", config_yaml="a: 1\n", info={"entry": "evaluate"}, unique=True)
    assert made.path == tmp_path / "run_2" and not made.path.is_symlink()  # a default name moves on
    os.rename(made.path, target / "kept")
    (link.unlink(), os.symlink(target / "kept", link))
    with pytest.raises(ConfigError, match=r"^resume='[^']*/run' is a symbolic link \(a run folder holds only"):
        RunFolder.open(link, entry="evaluate")
    assert RunFolder.open(target / "kept", entry="evaluate").info["entry"] == "evaluate"


def test_metric_rows_are_never_truncated_through_a_link(tmp_path):
    from uavrl.shell.loggers import truncate_csv_logs

    scalars = tmp_path / "run" / "metrics" / "scalars"
    scalars.mkdir(parents=True)
    (scalars / "own.csv").write_text("1,0.5\n2,0.25\n3,0.1\n")
    truncate_csv_logs(tmp_path / "run", 2)
    assert (scalars / "own.csv").read_text() == "1,0.5\n2,0.25\n"  # rows after the checkpoint's step dropped
    victim = tmp_path / "victim.csv"
    victim.write_text("1,2\n99999,3\n")
    os.symlink(victim, scalars / "linked.csv")
    with pytest.raises(ConfigError, match="symbolic link"):
        truncate_csv_logs(tmp_path / "run", 2)
    assert victim.read_text() == "1,2\n99999,3\n"


@pytest.mark.parametrize("rel", [".lock", "results.jsonl", "maps/pc.npy"])
def test_resume_refuses_a_run_folder_holding_a_link(tmp_path, finished, rel):
    run, _ = _evaluated(tmp_path, finished)
    victim = tmp_path / "victim.bin"
    victim.write_bytes(b"precious")
    (run / rel).unlink(missing_ok=True)
    os.symlink(victim, run / rel)
    p = uavrl("evaluate", f"resume={run}", cwd=tmp_path)
    refused(p, "evaluate", f"{rel} is a symbolic link")
    assert victim.read_bytes() == b"precious"


@pytest.mark.slow  # a training run: test_metric_rows_are_never_truncated_through_a_link is the quick check
def test_resumed_training_refuses_a_linked_metrics_csv(tmp_path):
    from helpers import TRAIN

    run = tmp_path / "T"
    proc, _ = start(
        "train",
        *TRAIN,
        "train.total_frames=512",
        "train.checkpoint_every=1",
        f"hydra.run.dir={run}",
        cwd=tmp_path,
        pause="iteration",
        tmp=tmp_path,
    )
    proc.send_signal(signal.SIGINT)
    assert proc.wait(120) == 130
    csvs = sorted((run / "metrics").rglob("*.csv"))
    assert csvs
    victim = tmp_path / "victim.csv"
    victim.write_text("1,2\n99999,3\n")
    csvs[0].unlink()
    os.symlink(victim, csvs[0])
    refused(uavrl("train", f"resume={run}", cwd=tmp_path), "train", "is a symbolic link")
    assert victim.read_text() == "1,2\n99999,3\n"


# ---- inputs of a resume --------------------------------------------------------------------------
def test_resume_refuses_a_designs_csv_that_changed(tmp_path):
    csv = tmp_path / "A.csv"
    csv.write_text(DESIGNS)
    run = tmp_path / "R"
    proc, _ = start(
        "evaluate",
        *EVAL,
        f"designs={csv}",
        "max_plots=0",
        "batch=1",
        f"hydra.run.dir={run}",
        cwd=tmp_path,
        pause="batch",
        tmp=tmp_path,
    )
    proc.send_signal(signal.SIGINT)
    assert proc.wait(120) == 130
    assert len((run / "results.jsonl").read_text().splitlines()) == 1
    recorded = strict(run / "run.json")["inputs"]["designs"]
    assert recorded["path"] == str(csv) and len(recorded["sha256"]) == 64
    csv.write_text(DESIGNS.replace("0.6,12", "0.61,12"))
    refused(uavrl("evaluate", f"resume={run}", cwd=tmp_path), "evaluate", f"designs='{csv}' changed")
    csv.write_text(DESIGNS)  # restored: the resume finishes the run
    p = uavrl("evaluate", f"resume={run}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert len((run / "results.jsonl").read_text().splitlines()) == 3


def test_resume_keeps_only_rows_whose_maps_were_written(tmp_path, finished):
    run, _ = _evaluated(tmp_path, finished)
    rows = (run / "results.jsonl").read_text().splitlines()
    pc = np.load(run / "maps" / "pc.npy", mmap_mode="r+")
    tmax = np.load(run / "maps" / "tmax_s.npy", mmap_mode="r+")
    assert np.isnan(pc).any() and np.isfinite(pc).all(axis=(1, 2)).sum() == 0  # NaN outside the cell, never 0
    kept = pc[1].copy()
    pc[1:] = np.nan  # as if stopped after row 1 was reported but before its maps reached the disk
    tmax[1:] = np.nan
    pc.flush()
    tmax.flush()
    del pc, tmax
    _interrupted(run)
    p = uavrl("evaluate", f"resume={run}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert len(p.stdout.strip().splitlines()) == 2  # rows 2 and 3 computed again
    assert (run / "results.jsonl").read_text().splitlines() == rows
    assert np.array_equal(np.load(run / "maps" / "pc.npy")[1], kept, equal_nan=True)


@pytest.mark.parametrize("damage", ["truncated", "int8", "shape"])
def test_resume_refuses_damaged_maps_in_one_line(tmp_path, finished, damage):
    run, _ = _evaluated(tmp_path, finished)
    path = run / "maps" / "pc.npy"
    m = np.load(path)
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[:40])
    elif damage == "int8":
        np.save(path, np.zeros(m.shape, dtype=np.int8))
    else:
        np.save(path, m[:2])
    _interrupted(run)
    before = {f: (run / f).read_bytes() for f in ("run.json", "results.jsonl", "maps/tmax_s.npy")}
    p = uavrl("evaluate", f"resume={run}", cwd=tmp_path)
    refused(p, "evaluate", "maps/pc.npy")
    assert ("not a map file" if damage == "truncated" else "this run needs float64") in p.stderr
    assert {f: (run / f).read_bytes() for f in before} == before  # refused before anything is written


@pytest.mark.parametrize("damage", ["deleted", "truncated"])
def test_a_finished_run_that_lost_its_result_is_rebuilt(tmp_path, damage):
    run = tmp_path / "O"
    args = ["optimizer=random", "budget=8", "validate=1", "env.grid_n=11", "env.dt=10", *EVAL, "figures=false"]
    assert uavrl("optimize", *args, f"hydra.run.dir={run}", cwd=tmp_path).returncode == 0
    before = strict(run / "result.json")
    if damage == "deleted":
        (run / "result.json").unlink()
    else:
        (run / "result.json").write_text((run / "result.json").read_text()[:50])
    p = uavrl("optimize", f"resume={run}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "result.json is missing or corrupt: rebuilding it" in p.stderr
    after = strict(run / "result.json")
    assert after["design"] == before["design"] and after["best"]["objective"] == before["best"]["objective"]
    p = uavrl("optimize", f"resume={run}", cwd=tmp_path)
    assert p.returncode == 0 and "nothing to do" in p.stderr


def test_a_finished_evaluation_rebuilds_its_grid_from_its_rows(tmp_path, finished):
    run, _ = _evaluated(tmp_path, finished)
    grid = np.load(run / "maps" / "grid.npz")["params"]
    (run / "maps" / "grid.npz").unlink()
    p = uavrl("evaluate", f"resume={run}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "maps/grid.npz is missing or corrupt" in p.stderr and p.stdout.strip() == ""  # no row recomputed
    assert np.array_equal(np.load(run / "maps" / "grid.npz")["params"], grid)


# ---- limits ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("entry", "arg", "needle"),
    [
        ("evaluate", "limits.memory_gib=1e308", "limits.memory_gib=1e+308 is out of range"),
        ("scan", "limits.disk_gib=1e308", "limits.disk_gib=1e+308 is out of range"),
        ("scan", "limits.hours=inf", "limits.hours=inf must be a finite number"),
        ("scan", "limits.hours=1e308", "limits.hours=1e+308 is out of range"),
        ("train", "agent.hidden=[65536,65536,65536]", "the networks (agent.hidden=[65536, 65536, 65536]"),
    ],
)
def test_limits_are_finite_and_every_allocation_is_estimated(tmp_path, entry, arg, needle):
    p = uavrl(entry, arg, "--validate-only", cwd=tmp_path, env={"UAVRL_EVAL_OVERHEAD_S": "0"})
    refused(p, entry, needle)


def test_time_estimate_adds_the_per_evaluation_cost(monkeypatch):
    from uavrl.shell.resources import CALIBRATION_ENV, Limits, Resolution, check_time

    res = Resolution(points=100, samples=10, power_samples=10, uavs=2, dim=2)  # 2e4 pairs: 1e-7 s at the rate
    monkeypatch.setenv(CALIBRATION_ENV, "0.01")
    pairs_s = 1000 * res.pair_tests() / 2e11
    expected = 1000 * 0.01 + pairs_s
    assert check_time(1000, res, Limits(hours=1.001 * expected / 3600), "w", "h") == pytest.approx(expected, rel=1e-12)
    with pytest.raises(ConfigError, match=r"takes at least .* limits.hours allows .*: use scan.n <= 31$"):
        check_time(
            1000,
            res,
            Limits(hours=0.999 * expected / 3600),
            "w",
            lambda per: f"use scan.n <= {int((0.999 * expected / per) ** 0.5)}",
        )
    monkeypatch.setenv(CALIBRATION_ENV, "-1")
    with pytest.raises(ConfigError, match=CALIBRATION_ENV):
        check_time(1e6, res, Limits(hours=0.001), "w", "h")


def test_the_time_estimate_counts_the_channel_assignment_by_proximity(monkeypatch):
    # channels by proximity score S(N, K) partitions x N (N - 1) / 2 UAV pairs at every sample
    # (1701 x 28 at N = 8, K = 4); the lower bound adds them at PARTITION_OPS_PER_S, static
    # channels and a single partition (K = 1 or K = N) add nothing
    from uavrl.physics import CoverageSpec, EnergySpec, Scenario, make_curve
    from uavrl.shell.resources import (
        CALIBRATION_ENV,
        PAIR_TESTS_PER_S,
        PARTITION_OPS_PER_S,
        Limits,
        check_time,
        resolution_of,
    )

    def res(**kw):
        return resolution_of(make_curve("oval", Scenario(**kw)), CoverageSpec(grid_n=101, dt=0.1), EnergySpec())

    static = res(N=8, channels=(0, 1, 2, 3, 0, 1, 2, 3))
    near = res(N=8, channels=(0, 1, 2, 3, 0, 1, 2, 3), assignment="proximity")
    assert static.partition_scores == 0.0 and static.samples == near.samples == 10000
    assert near.partition_scores == 1701 * 28 * 10000
    assert near.least_seconds() == pytest.approx(
        near.pair_tests() / PAIR_TESTS_PER_S + 1701 * 28 * 1e4 / PARTITION_OPS_PER_S, rel=1e-12
    )
    assert res(N=8, channels=(0,) * 8, assignment="proximity").partition_scores == 0.0
    assert res(N=5, channels=(0, 1, 2, 3, 4), assignment="proximity").partition_scores == 0.0
    assert res(N=5, channels=(0, 1, 0, 1, 0), assignment="proximity").partition_scores == 15 * 10 * 10000
    monkeypatch.setenv(CALIBRATION_ENV, "0")
    hours = 1000 * (static.least_seconds() + near.least_seconds()) / 2 / 3600  # between the two bounds
    assert check_time(1000, static, Limits(hours=hours), "w", "h") == pytest.approx(1000 * static.least_seconds())
    with pytest.raises(ConfigError, match="takes at least"):
        check_time(1000, near, Limits(hours=hours), "w", "h")


def test_the_memory_estimate_counts_bytes_not_elements():
    """One design's estimate is at least the bytes of the coverage positions the evaluation really
    holds ((N, T, 2) float64, measured on a tensor the curve returns), and a resolution whose positions
    alone exceed limits.memory_gib is refused before anything is allocated. Guards the positions
    counted in elements instead of bytes (``8 * n * t * 8`` -> ``8 * n * t``: 8x too small, so a
    request the machine cannot hold passes and the out-of-memory killer ends the run)."""
    import torch

    from uavrl.physics import CoverageSpec, EnergySpec, Scenario, make_curve
    from uavrl.shell.resources import GIB, Limits, check_evaluation, resolution_of

    curve = make_curve("spiral", Scenario())
    res = resolution_of(curve, CoverageSpec(grid_n=5, dt=0.01), EnergySpec(dt=50.0))  # 1e5 samples, few points
    t = torch.arange(res.samples, dtype=torch.float64) * 0.01
    pos = curve.positions(curve.default_design(), t)
    assert pos.shape[-2] == res.samples == 100_000
    held = pos.numel() * pos.element_size()  # 8e6 bytes for one design
    assert res.bytes_per_design("native") >= held
    # 1e9 samples: the positions alone are 80 GB; a 40 GiB limit must refuse without computing them
    huge = resolution_of(curve, CoverageSpec(grid_n=5, dt=1e-6), EnergySpec(dt=50.0))
    assert huge.samples == 10**9
    with pytest.raises(ConfigError, match="limits.memory_gib"):
        check_evaluation(
            huge,
            Limits(memory_gib=16 * huge.uavs * huge.samples / GIB / 2),
            "native",
            {"coverage.dt": 1e-6, "coverage.grid_n": 5},
        )


COARSE = ("env.grid_n=3", "env.dt=200")  # 19 grid points, 5 samples: ~1e-9 s of coverage pairs per evaluation


@pytest.mark.parametrize(
    ("entry", "args", "needle"),
    [
        ("optimize", ("budget=10000000000", "limits.hours=1"), "budget=10000000000 (1e+10 evaluations) takes at least"),
        ("scan", ("scan.n=1000", "limits.hours=0.01"), "limits.hours allows 0.01 h: use scan.n <="),
    ],
)
def test_limits_hours_refuses_what_this_machine_cannot_finish(tmp_path, entry, args, needle):
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache"), "UAVRL_EVAL_OVERHEAD_S": ""}
    p = uavrl(entry, *COARSE, *args, "--validate-only", cwd=tmp_path, env=env)
    refused(p, entry, needle)
    cache = json.loads((tmp_path / "cache" / "uavrl" / "calibration.json").read_text())
    (per,) = cache.values()
    assert 0 < per < 0.05  # measured once, cached per machine
    # the coverage pairs alone would pass: it is the per-evaluation cost that refuses (the disk limit
    # lifted: validation checks the outputs too, and 1e10 evaluations may trace up to 1.6 TB)
    p = uavrl(
        entry,
        *COARSE,
        *args,
        "limits.disk_gib=1e6",
        "--validate-only",
        cwd=tmp_path,
        env={"UAVRL_EVAL_OVERHEAD_S": "0"},
    )
    assert p.returncode == 0, p.stderr


# ---- bench ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_bench_interrupted_ends_its_worker_and_removes_its_folder(tmp_path, sig, code):
    out = tmp_path / "bench"
    proc, marker = start(
        "bench",
        "--quick",
        "--backends",
        "native",
        "--updates",
        "none",
        "--out",
        str(out),
        cwd=tmp_path,
        pause="worker",
        tmp=tmp_path,
    )
    worker = int(marker.read_text().split()[0])
    assert worker != proc.pid and out.is_dir()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == (
        f"uavrl.bench: interrupted by signal {int(sig)}; the unfinished run folder was removed (a benchmark "
        "restarts from its beginning)"
    ), err
    assert not out.exists()
    try:
        with pytest.raises(ProcessLookupError):  # the worker was ended (and reaped), not orphaned
            os.kill(worker, 0)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.kill(worker, signal.SIGKILL)  # never leave an orphan behind, even when the test fails


def test_resume_refuses_a_plugin_module_that_changed(tmp_path, monkeypatch):
    from omegaconf import OmegaConf

    from uavrl.shell.app import check_inputs, input_digests
    from uavrl.evaluate import ENTRY

    module = tmp_path / "my_plugin_mod.py"
    module.write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("UAVRL_PLUGINS", "my_plugin_mod")
    cfg = OmegaConf.create({"designs": None})
    inputs = input_digests(ENTRY, cfg)
    assert inputs["plugin:my_plugin_mod"]["path"] == str(module)
    folder = RunFolder.create(
        tmp_path / "run",
        key="hydra.run.dir",
        config_yaml="{}\n",
        info={"entry": "evaluate", "inputs": inputs},
        unique=False,
    )
    check_inputs(ENTRY, folder, cfg)  # unchanged: continues
    module.write_text("X = 2\n")
    with pytest.raises(ConfigError, match=r"plugin:my_plugin_mod='.*my_plugin_mod.py' changed since the run started"):
        check_inputs(ENTRY, folder, cfg)
    module.write_text("X = 1\n")
    monkeypatch.setenv("UAVRL_PLUGINS", "")
    with pytest.raises(ConfigError, match="plugin:my_plugin_mod='.*' is gone"):
        check_inputs(ENTRY, folder, cfg)


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
def test_a_folder_where_none_can_be_made_is_refused_up_front(tmp_path):
    # /proc passes the permission bits for root yet holds no new folder: the probe folder finds out
    from uavrl.shell.runs import check_writable_folder

    with pytest.raises(ConfigError, match=r"plan.dir='/proc/x/y': no folder can be created in '/proc'"):
        check_writable_folder("/proc/x/y", "plan.dir")
    check_writable_folder(tmp_path / "new" / "run", "plan.dir")  # a writable ancestor passes
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # and nothing is left there


def test_a_run_folder_keeps_hydras_overrides_a_log_and_the_source_commit(tmp_path):
    """.hydra/overrides.yaml lists the overrides (YAML that reads back to them), run.log the lines
    printed (a bar's last state, no escape codes), run.json the git commit of this checkout."""
    import subprocess

    import yaml

    from uavrl.shell.runs import LOG_FILE, OVERRIDES_FILE, logged_stderr, source_revision

    out = tmp_path / "run"
    p = uavrl("evaluate", "coverage.grid_n=11", "coverage.dt=10", "curve.k=0.7", f"hydra.run.dir={out}", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    # the task's overrides, as Hydra's own overrides.yaml (hydra.* settings are not the experiment's)
    assert yaml.safe_load((out / OVERRIDES_FILE).read_text()) == ["coverage.grid_n=11", "coverage.dt=10", "curve.k=0.7"]
    log = (out / LOG_FILE).read_text().splitlines()
    assert log[0] == f"run folder: {out}" and any(line.startswith("1 design(s) in ") for line in log)
    info = json.loads((out / "run.json").read_text())
    here = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).parent)
    if here.returncode == 0:  # (a checkout: the commit this test runs)
        assert info["source"]["commit"] == here.stdout.strip() == source_revision()["commit"]
    # a bar redrawn in place and escape codes: the log keeps the bar's last state only
    import sys

    with logged_stderr(tmp_path / "bar.log"):
        sys.stderr.write("bar  10%\rbar  50%\rbar 100%\n\x1b[Aline two\n")
    assert (tmp_path / "bar.log").read_text() == "bar 100%\nline two\n"
