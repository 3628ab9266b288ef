"""Time estimates from this machine's measured rates (uavrl.shell.estimates) and the study's progress lines.

The suite runs under the fixed rates of conftest.py (``$UAVRL_RATES``), so every printed estimate is
the same on every machine; ``test_rates_are_measured_once_and_cached`` times the real probes."""

import json
import math
import subprocess

import pytest
from helpers import uavrl

from uavrl.shell import estimates, orchestrator, resources
from uavrl.shell.resources import JobRecord, Resolution

FIXED = json.loads(__import__("os").environ["UAVRL_RATES"])


def rates() -> estimates.Rates:
    return estimates.rates()


def test_evaluation_seconds_interpolate_the_probes_in_log_log():
    """Exact at each probe, the geometric mean half-way (in log pairs) between two, the coarsest
    probe's time below it, proportional beyond the finest, x shared_factor with shared channels."""
    r = estimates.Rates((1e4, 1e6, 1e8), (0.001, 0.004, 0.1), 3.0)
    for p, s in zip(r.pairs, r.seconds):
        assert r.evaluation_s(p) == pytest.approx(s, rel=1e-12)
    assert r.evaluation_s(1e5) == pytest.approx(math.sqrt(0.001 * 0.004), rel=1e-12)
    assert r.evaluation_s(1e7) == pytest.approx(math.sqrt(0.004 * 0.1), rel=1e-12)
    assert r.evaluation_s(10.0) == 0.001
    assert r.evaluation_s(3e8) == pytest.approx(0.3, rel=1e-12)
    assert r.evaluation_s(1e6, shared=True) == pytest.approx(0.012, rel=1e-12)


def test_a_jobs_expectation_adds_its_work_figures_and_validation():
    """job_seconds = evaluations x the interpolated rate + updates x the update time + figures x
    figure_s + the job's validation time (each term a slip apart)."""
    res = Resolution(points=1000, samples=2000, power_samples=1000, uavs=5, dim=2)  # 1e7 pairs
    r = rates()
    per = r.evaluation_s(1e7)
    assert per > 0
    job = JobRecord([(100, res)], [], 0.7, 3)
    assert estimates.job_seconds(job) == pytest.approx(100 * per + 3 * FIXED["figure_s"] + 0.7, rel=1e-12)
    shared = Resolution(points=1000, samples=2000, power_samples=1000, uavs=5, dim=2, shared=True)
    assert estimates.work_seconds([(10, shared)], []) == pytest.approx(10 * per * FIXED["shared_factor"], rel=1e-12)
    size = (2, (8, 8), 4)
    assert estimates.work_seconds([], [(50, size)]) == pytest.approx(50 * estimates.update_seconds(*size), rel=1e-12)


def test_the_progress_line_scales_what_is_left_by_the_pace_so_far():
    """Three jobs expected 10, 10 and 20 s: before the first nothing is known (the expectation, 40 s);
    after two that took 40 s (twice their 20 s) the last is expected to take twice its 20 s."""
    assert estimates.progress_line("p", [10.0, 10.0, 20.0], 0.0, 0) == "p: job 1 of 3, 0 s elapsed, about 40 s left"
    assert estimates.progress_line("p", [10.0, 10.0, 20.0], 40.0, 2) == "p: job 3 of 3, 40 s elapsed, about 40 s left"
    assert estimates.progress_line("p", [10.0, 10.0, 20.0], 10.0, 2) == "p: job 3 of 3, 10 s elapsed, about 10 s left"


def test_jobs_print_the_studys_progress_under_its_announcement(monkeypatch, capsys):
    monkeypatch.delenv(estimates.PROGRESS_ENV, raising=False)
    estimates.job_starting()
    assert capsys.readouterr().err == ""  # no study: no line
    estimates.set_progress("uavrl.x", (5.0, 5.0, 5.0), 0.0, 1)  # one job before this phase
    try:
        estimates.job_starting()
        estimates.job_starting()
        estimates.job_starting()  # a fourth job of a three-job study: no line
        err = capsys.readouterr().err.splitlines()
        assert [e.split(",")[0] for e in err] == ["uavrl.x: job 2 of 3", "uavrl.x: job 3 of 3"]
        estimates.set_progress("uavrl.x", (5.0, 5.0), 0.0, 0, lines=False)  # a study with its own bar
        estimates.job_starting()
        assert capsys.readouterr().err == ""
    finally:
        estimates.clear_progress()


def test_rates_from_the_environment_are_checked(monkeypatch):
    monkeypatch.setenv(estimates.RATES_ENV, '{"pairs": [1, 2], "seconds": [1]}')
    with pytest.raises(Exception, match="UAVRL_RATES: allowed JSON with pairs, seconds, shared_factor"):
        estimates.rates()
    monkeypatch.setenv(estimates.RATES_ENV, json.dumps({**FIXED, "seconds": [0.1, -1, 0.2]}))
    with pytest.raises(Exception, match="as many positive pairs as seconds"):
        estimates.rates()
    monkeypatch.setenv(estimates.RATES_ENV, json.dumps({k: v for k, v in FIXED.items() if k != "startup_s"}))
    assert estimates.rates().shared_factor == FIXED["shared_factor"]  # (evaluations need no process rates)
    with pytest.raises(Exception, match="allowed JSON with figure_s, first_figures_s, startup_s"):
        estimates.process_rates()


def test_rates_are_measured_once_and_cached(tmp_path, monkeypatch):
    """The real probes (a few seconds): positive, growing with the pairs, cached in calibration.json
    and read back without measuring again; the process rates only when asked for."""
    monkeypatch.delenv(estimates.RATES_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(estimates, "_MEASURED", {})
    r = estimates.rates()
    assert all(s > 0 for s in r.seconds) and r.seconds[0] < r.seconds[-1]
    assert r.pairs == tuple(estimates._probe_pairs(n, dt) for n, dt in estimates.PROBES)
    assert r.shared_factor >= 1
    cache = json.loads((tmp_path / "uavrl" / "calibration.json").read_text())
    assert any(k.startswith("rates|") for k in cache) and not any(k.startswith("process|") for k in cache)
    p = estimates.process_rates()
    assert p.figure_s > 0 and p.startup_s > 0 and p.first_figures_s >= 0
    monkeypatch.setattr(estimates, "_MEASURED", {})
    monkeypatch.setattr(estimates, "measure_rates", lambda: pytest.fail("measured again"))
    monkeypatch.setattr(estimates, "measure_process_rates", lambda: pytest.fail("measured again"))
    assert estimates.rates() == r and estimates.process_rates() == p


def test_a_training_records_the_gradient_updates_it_runs(tmp_path):
    """The ledger's gradient updates of a training equal the updates its result counts: 128 frames in
    batches of 32 after 64 random ones (batches 2-4 update), 4 updates a batch = 12."""
    args = [
        "problem=P1",
        "train=quick",
        "train.total_frames=128",
        "train.init_random_frames=64",
        "train.frames_per_batch=32",
        "train.updates_per_batch=4",
        "env.grid_n=11",
        "env.dt=10",
        "env.n_steps=3",
        "coverage.grid_n=11",
        "coverage.dt=10",
        "agent.batch_size=32",
        "logger=none",
    ]
    out = tmp_path / "run"
    with resources.time_ledger() as ledger:
        p = uavrl("train", f"hydra.run.dir={out}", *args, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    result = json.loads((out / "result.json").read_text())
    assert result["gradient_updates"] == 12
    assert sum(n for n, _ in ledger.updates) == 12
    assert (
        "torchrl.collectors" in ledger.imports and ledger.figures == 4
    )  # convergence, learning curve, best maps, paths


def test_a_study_expects_each_job_and_a_process_start_per_phase(tmp_path, monkeypatch):
    """orchestrator.validate(estimate=True): one expectation per job; a phase run as its own process
    adds the start-up rate (100 s here, far above the validation's own time) to its first job, one
    run in this process does not."""
    monkeypatch.setenv(estimates.RATES_ENV, json.dumps({**FIXED, "startup_s": 100.0, "first_figures_s": 0.0}))
    phase = orchestrator.Phase(
        "ev",
        "evaluate",
        ("coverage.grid_n=11", "coverage.dt=10", "curve.k=0.7,0.8", f"hydra.sweep.dir={tmp_path / 'sweep'}"),
        "two designs",
    )
    apart = orchestrator.validate([phase], [], estimate=True)
    here = orchestrator.validate([phase], [], estimate=True, here=True)
    assert apart.error is None and apart.jobs == 2 and len(apart.expected) == 2 and apart.per_phase == (2,)
    # the first job also carries the phase's validation again (timed: a few seconds at most)
    assert 95 < apart.expected[0] - here.expected[0] < 105
    assert here.expected[0] < 10 and abs(apart.expected[1] - here.expected[1]) < 5
    assert not (tmp_path / "sweep").exists()


def test_a_study_shows_it_is_checking_on_a_terminal_and_leaves_no_trace(tmp_path, monkeypatch):
    """A study's validation (about a second a job for compare) shows one line on a terminal while it
    runs and erases it after, so a refusal stays one line; a redirected stream gets nothing."""
    import io

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty, log = Tty(), io.StringIO()
    with estimates.transient_line("uavrl.x: checking", tty):
        tty.write("|inside|")
    assert tty.getvalue() == "uavrl.x: checking|inside|\r\x1b[K"
    with estimates.transient_line("uavrl.x: checking", log):
        pass
    assert log.getvalue() == ""
    monkeypatch.setattr("sys.stderr", tty)
    phase = orchestrator.Phase(
        "ev",
        "evaluate",
        ("coverage.grid_n=11", "coverage.dt=10", "curve.k=0.7,0.8", f"hydra.sweep.dir={tmp_path / 'sweep'}"),
        "two designs",
    )
    before = len(tty.getvalue())
    orchestrator.validate([phase, phase], [], what="the cells", prog="uavrl.x")
    assert tty.getvalue()[before:].startswith(
        "uavrl.x: checking the cells of 2 phase(s) before the first runs (configs, limits, run folders)"
    )
    assert tty.getvalue().endswith("\r\x1b[K")


def test_a_sweep_says_what_it_expects_and_counts_its_jobs(tmp_path):
    out = tmp_path / "sweep"
    p = uavrl(
        "evaluate",
        "-m",
        "coverage.grid_n=11",
        "coverage.dt=10",
        "curve.k=0.7,0.8",
        f"hydra.sweep.dir={out}",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stderr.splitlines()
    said = next(x for x in lines if "sweep job(s) validated" in x)
    assert "expected to take about" in said and "in all) on this machine" in said
    assert [x.split(",")[0] for x in lines if ": job " in x] == [
        "uavrl.evaluate: job 1 of 2",
        "uavrl.evaluate: job 2 of 2",
    ]


def test_process_age_is_this_process_wall_time():
    age = estimates.process_age_s()
    assert 0 < age < 3600 * 24 * 30
    child = subprocess.run(
        [
            __import__("sys").executable,
            "-c",
            "import time; time.sleep(0.3); from uavrl.shell.estimates import process_age_s as a; print(a())",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert 0.3 <= float(child.stdout) < 30


def test_an_estimate_is_never_printed_below_the_lower_bound_beside_it(monkeypatch, capsys):
    """The measured rates come from a five-UAV probe on own channels; where they price a job below the
    optimistic lower bound (e.g. shared channels at 30 UAVs), the printed estimate is the bound, so a
    line never reads "about 26 min ... at least 31 min"."""
    from uavrl.shell import estimates

    assert estimates.at_least(60.0, 90.0) == 90.0 and estimates.at_least(120.0, 90.0) == 120.0
    monkeypatch.setattr(estimates, "process_age_s", lambda: 0.0)
    estimates.announce("uavrl.x", 3, (10.0, 20.0), 1800.0)
    err = capsys.readouterr().err
    assert "expected to take about 30 min more (30 min in all)" in err and "at least 30 min" in err
