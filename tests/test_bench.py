"""`make bench`: its command line, and (slow) one real quick run."""

import json
import os
import subprocess
import sys

import pytest
import torch
from helpers import entry_process


def bench(*args: str) -> subprocess.CompletedProcess:
    """``python -m uavrl.bench args`` as a process of its own, in this environment, with no time limit."""
    return entry_process("bench", *args, env=os.environ, timeout=None)


def test_unknown_backend_is_refused():
    p = bench("--backends", "native,gpu")
    assert p.returncode == 2 and "--backends: 'gpu' is not a known backend: allowed native, torch" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_quick_bench_writes_results(tmp_path):
    out = tmp_path / "bench"
    p = bench("--quick", "--backends", "native", "--out", str(out))
    assert p.returncode == 0, p.stderr
    report = json.loads((out / "bench.json").read_text())
    assert {u["variant"] for u in report["update_step"]} == {"eager", "compiled"}
    assert all(u["updates_per_s"] > 0 and u["updates"] > 0 for u in report["update_step"])
    rows = report["results"]
    assert {(r["curve"], r["grid_n"], r["batch"], r["backend"]) for r in rows} == {
        (c, n, 1, "native") for c in ("spiral", "oval") for n in (101, 41)
    }
    for r in rows:
        assert r["evals_per_s"] > 0 and r["reference_evals_per_s"] > 0 and r["tests_per_eval"] > 0
        # quiet and beside the neighbour, under the measured and the fixed thread policy
        for key in ("busy_evals_per_s", "fixed_policy_evals_per_s", "fixed_policy_busy_evals_per_s"):
            assert r[key] > 0, key
        assert 1 <= r["kernel_threads"] and 1 <= r["busy_kernel_threads"]
    # the floors at (101, 0.1 s, batch 1), both curves, both columns, judged on the measured numbers
    floors = {(f["curve"], f["condition"]): f for f in report["floors"]}
    assert set(floors) == {(c, cond) for c in ("spiral", "oval") for cond in ("quiet", "busy")}
    by_curve = {r["curve"]: r for r in rows if r["grid_n"] == 101}
    for r in by_curve.values():  # the floors' setting: three windows of each column, in turn, the median reported
        for prefix in ("", "busy_", "fixed_policy_", "fixed_policy_busy_"):
            windows = r[prefix + "windows_evals_per_s"]
            assert len(windows) == 3 and r[prefix + "evals_per_s"] == sorted(windows)[1], (prefix, windows)
    for (c, cond), f in floors.items():
        got = by_curve[c]["evals_per_s" if cond == "quiet" else "busy_evals_per_s"]
        assert f["evals_per_s"] == got and f["met"] == (got >= f["floor_evals_per_s"])
    assert "| spiral | 101 | 0.1 | 1 | native |" in p.stdout and "beside a neighbour" in p.stdout
    # shared channels (every UAV on one): the quick run times (41, 1 s, batch 64) natively, floor beside it
    sinr = {(r["curve"], r["grid_n"], r["batch"], r["backend"]): r for r in report["sinr"]}
    assert set(sinr) == {(c, 41, 64, "native") for c in ("spiral", "oval")}
    for r in sinr.values():
        assert r["channels"] == "shared" and r["evals_per_s"] > 0 and r["floor_evals_per_s"] == 300.0
        assert r["met"] == (r["evals_per_s"] >= 300.0)
    assert "shared channels spiral (41, 1 s, batch 64) native:" in p.stdout
    # channels by proximity: (41, 1 s, batch 64) natively for both families, no floor
    prox = {(r["curve"], r["grid_n"], r["batch"], r["backend"]): r for r in report["proximity"]}
    assert set(prox) == {(c, 41, 64, "native") for c in ("spiral", "oval")}
    assert all(r["channels"] == "proximity" and r["evals_per_s"] > 0 and r["met"] is None for r in prox.values())
    assert "channels by proximity spiral (41, 1 s, batch 64) native:" in p.stdout
    # the free-form family (71 parameters) through the same evaluator: (41, 1 s, batch 64), its floor beside it
    (free,) = report["free_form"]
    assert (free["curve"], free["grid_n"], free["batch"], free["floor_evals_per_s"]) == ("fourier", 41, 64, 1000.0)
    assert free["evals_per_s"] > 0 and free["met"] == (free["evals_per_s"] >= 1000.0)
    assert "free-form fourier (41, 1 s, batch 64) native:" in p.stdout
    # box designs and the command line over a designs file: the first family at the first setting
    (box,) = report["box"]
    assert (box["curve"], box["grid_n"], box["batch"], box["designs"]) == ("spiral", 101, 16, "box")
    assert box["evals_per_s"] > 0 and box["speedup_vs_reference"] == box["evals_per_s"] / box["reference_evals_per_s"]
    (cli,) = report["cli"]
    assert (cli["curve"], cli["grid_n"], cli["dt_s"], cli["batch"]) == ("spiral", 101, 0.1, 16)
    assert cli["evals_per_s"] > 0 and cli["evaluate_designs_evals_per_s"] > 0 and cli["reference_evals_per_s"] > 0
    assert "box designs spiral (101, 0.1 s, batch 16) native:" in p.stdout
    # the flight envelope's CPU time a design against its target (the first family with --quick)
    (env,) = report["envelope"]
    assert (env["curve"], env["batch"], env["target_ms"]) == ("spiral", 256, 1.0) and len(
        env["rounds_cpu_ms_per_design"]
    ) == 3
    assert env["cpu_ms_per_design"] == sorted(env["rounds_cpu_ms_per_design"])[1]  # the median round
    assert env["met"] == (env["cpu_ms_per_design"] <= 1.0)
    assert (
        f"flight envelope spiral (box designs, batch 256, flight.dt 0.1 s): {env['cpu_ms_per_design']:.2f}" in p.stdout
    )
    assert "command line spiral (101, 0.1 s, batch 16) over 64 designs:" in p.stdout


def test_floors_are_judged_on_the_right_column():
    # check_floors reads the quiet column for 'quiet' and the neighbour's for 'busy', >= the floor
    from uavrl.bench import FLOORS, check_floors

    row = {
        "curve": "spiral",
        "grid_n": 101,
        "dt_s": 0.1,
        "batch": 1,
        "backend": "native",
        "evals_per_s": 100.0,
        "busy_evals_per_s": 49.9,
    }
    out = {f["condition"]: f for f in check_floors([row, {**row, "backend": "torch", "evals_per_s": 1.0}])}
    assert {(n, d, b, cond) for n, d, b, cond, _ in FLOORS} == {(101, 0.1, 1, "quiet"), (101, 0.1, 1, "busy")}
    assert out["quiet"]["curve"] == "spiral"  # every family timed is judged, named by its row
    assert out["quiet"]["met"] and out["quiet"]["evals_per_s"] == 100.0 and out["quiet"]["floor_evals_per_s"] == 100.0
    assert not out["busy"]["met"] and out["busy"]["evals_per_s"] == 49.9 and out["busy"]["floor_evals_per_s"] == 50.0


def test_a_column_reports_its_median_window():
    from uavrl.bench import median_window

    windows = [{"evals_per_s": v, "i": i} for i, v in enumerate([120.0, 80.0, 101.0])]
    assert median_window(windows)["i"] == 2  # 101: neither the fast nor the slow minute
    assert median_window(windows[:2])["evals_per_s"] == 80.0  # an even count: the lower middle
    assert median_window(windows[:1])["i"] == 0


def test_neighbour_runs_only_while_asked(monkeypatch):
    import os

    from uavrl import bench as b

    seen = []
    real = b.subprocess.Popen

    def spy(*a, **k):
        proc = real(*a, **k)
        seen.append(proc)
        return proc

    monkeypatch.setattr(b.subprocess, "Popen", spy)
    with b.neighbour(False):
        assert not seen  # quiet: no process
    with b.neighbour(True):
        assert len(seen) == 1 and seen[0].poll() is None  # spinning
    assert seen[0].poll() is not None  # ended with the block, and reaped
    with pytest.raises(ProcessLookupError):
        os.kill(seen[0].pid, 0)


def test_bench_designs_come_from_the_family_config():
    """The batch's designs: the family's default design (its YAML) with each searched parameter moved
    within +-20 % of its box width, inside the box; unsearched ones (tau) at their value."""
    from uavrl.bench import JITTER, _designs, default_curves
    from uavrl.configuration.config import compose
    from uavrl.physics import CURVES

    assert default_curves() == ("spiral", "oval")
    for curve in default_curves():
        cfg = compose("evaluate", [f"curve={curve}"]).curve
        names = CURVES[curve].param_names
        d = _designs(curve, 64)
        assert d.shape == (64, len(names)) and len({tuple(r) for r in d.tolist()}) > 32
        for j, n in enumerate(names):
            lo, hi = cfg.box[n]
            assert bool((d[:, j] >= lo).all() and (d[:, j] <= hi).all()), n
            if n in cfg.search:
                assert float((d[:, j] - cfg[n]).abs().max()) <= JITTER * (hi - lo) + 1e-9, n
            else:
                assert bool((d[:, j] == cfg[n]).all()), n


def test_bench_refuses_an_unknown_family_on_one_line(tmp_path):
    from helpers import uavrl

    p = uavrl("bench", "--curves", "spiral,nope", "--out", str(tmp_path / "b"), cwd=tmp_path)
    assert p.returncode == 2 and p.stderr.strip().splitlines() == [
        "uavrl.bench: error: --curves='nope' is not a known option: allowed formation, fourier, oval, spiral"
    ], p.stderr
    assert not (tmp_path / "b").exists()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="VmHWM is Linux's")
def test_a_workers_peak_memory_is_its_own():
    # a worker's peak RSS must not include the bench process's: rusage's maximum carries the
    # parent's RSS across fork and exec (a child of a 1 GB parent read >= 1 GB), VmHWM does not
    from uavrl.bench import _rss_mb

    ballast = bytearray(800 * 2**20)  # 800 MB, every page touched
    for i in range(0, len(ballast), 4096):
        ballast[i] = 1
    parent = _rss_mb()
    child = float(
        subprocess.run(
            [sys.executable, "-c", "from uavrl.bench import _rss_mb; print(_rss_mb())"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )
    assert parent > 800 and child < parent - 700, (parent, child)
    del ballast


@pytest.mark.parametrize(
    "args, line",
    [
        (["--curves", "spiral,spiral"], "--curves='spiral,spiral' lists 'spiral' twice: list each once"),
        (["--curves", ""], "--curves='' has an empty item: allowed a comma-separated list, each item named"),
        (
            ["--curves", "spiral,"],
            "--curves='spiral,' has an empty item: allowed a comma-separated list, each item named",
        ),
        (["--backends", ""], "--backends='' has an empty item: allowed a comma-separated list, each item named"),
        (["--updates", "eager,eager"], "--updates='eager,eager' lists 'eager' twice: list each once"),
        (["--min-time", "1e12"], "--min-time=1e+12 is out of range: allowed > 0 and <= 3600 (s)"),
        (["--min-time", "inf"], "--min-time=inf is out of range: allowed > 0 and <= 3600 (s)"),
        (["--min-time", "nan"], "--min-time=nan is out of range: allowed > 0 and <= 3600 (s)"),
    ],
)
def test_a_flag_list_or_time_that_cannot_be_meant_is_one_line(tmp_path, capsys, args, line):
    """Guards the flags' lists read with empty items dropped (``--curves ''`` timed the default
    families), duplicates kept (one family timed twice) and --min-time unbounded (1e12 s accepted)."""
    from uavrl.bench import main

    out = tmp_path / "b"
    assert main([*args, "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"uavrl.bench: error: {line}"]
    assert not out.exists()


def test_box_designs_cover_the_whole_search_box():
    """spread="box": each searched parameter uniform over its whole box (well past the +-20 % of the
    floors' designs), unsearched ones at their value; distinct and fixed by the seed."""
    from uavrl.bench import JITTER, _designs, default_curves
    from uavrl.configuration.config import compose
    from uavrl.physics import CURVES

    for curve in default_curves():
        cfg = compose("evaluate", [f"curve={curve}"]).curve
        d = _designs(curve, 64, "box")
        assert torch.equal(d, _designs(curve, 64, "box")) and len({tuple(r) for r in d.tolist()}) == 64
        for j, n in enumerate(CURVES[curve].param_names):
            lo, hi = cfg.box[n]
            assert bool((d[:, j] >= lo).all() and (d[:, j] <= hi).all()), n
            if n in cfg.search:  # 64 uniform draws reach both outer fifths of the box, past the jitter
                assert float(d[:, j].min()) < lo + 0.2 * (hi - lo) and float(d[:, j].max()) > hi - 0.2 * (hi - lo), n
                assert float((d[:, j] - cfg[n]).abs().max()) > JITTER * (hi - lo), n
            elif n != "a":  # (the oval keeps a <= b: a may be lowered to b)
                assert bool((d[:, j] == cfg[n]).all()), n


def test_box_and_command_line_rows_carry_the_reference_of_their_designs(monkeypatch):
    """The rows' figures: the native rate, the reference timed on the same (box) designs in the same
    run, the speed-up; the command line's row with evaluate_designs beside it. --quick: the first
    family, the first setting."""
    from uavrl import bench as b

    calls = []

    def fake(args, what):
        calls.append(args)
        if "--cli-worker" in args:
            return {
                "evals_per_s": 90.0,
                "evaluate_designs_evals_per_s": 100.0,
                "cli_over_evaluate_designs": 0.9,
                "designs": b.CLI_DESIGNS,
                "peak_rss_mb": 1.0,
            }
        rate = 2.0 if "reference" in args else 400.0
        return {"evals_per_s": rate, "peak_rss_mb": 1.0, "kernel_threads": 1}

    monkeypatch.setattr(b, "_spawn", fake)
    monkeypatch.setattr(b, "_BOX_REFERENCE", {})
    box = b.box_rows(["spiral", "oval"], ["native"], False, "1")
    assert [(r["curve"], r["designs"]) for r in box] == [("spiral", "box"), ("oval", "box")]
    assert all(r["reference_evals_per_s"] == 2.0 and r["speedup_vs_reference"] == 200.0 for r in box)
    refs = [a for a in calls if "reference" in a]
    assert refs and all(a[-1] == "box" for a in refs)  # the reference reads the same box designs
    calls.clear()
    cli = b.cli_rows(["spiral", "oval"], ["native"], False, "1")
    assert [(r["curve"], r["grid_n"], r["dt_s"]) for r in cli] == [
        (c, n, dt) for c in ("spiral", "oval") for n, dt, _ in b.CLI_SETTINGS
    ]
    assert all(r["cli_over_evaluate_designs"] == 0.9 and r["speedup_vs_reference"] == 45.0 for r in cli)
    # the reference of the box designs at (101, 0.1 s) is timed once for both kinds of row
    assert [a for a in calls if "reference" in a] == [
        ["--min-time", "1", "--worker", c, "101", "50.0", "1", "reference", "measured", "own", "box"]
        for c in ("spiral", "oval")
    ]
    assert len(b.cli_rows(["spiral", "oval"], ["native"], True, "1")) == 1
    assert b.box_rows(["spiral"], ["torch"], False, "1") == []  # native rows only


def test_the_command_line_worker_times_the_command_against_evaluate_designs(monkeypatch, tmp_path):
    """cli_worker in this process at a tiny setting: both sides timed over the same file's designs,
    three windows each, their medians and ratio reported."""
    from uavrl import bench as b

    monkeypatch.setattr(b, "CLI_DESIGNS", 6)
    got = b.cli_worker("spiral", 11, 50.0, 2, 0.01)
    assert got["designs"] == 6 and got["evals_per_s"] > 0 and got["evaluate_designs_evals_per_s"] > 0
    assert len(got["windows_evals_per_s"]) == len(got["evaluate_designs_windows_evals_per_s"]) == b.CLI_ROUNDS
    assert got["evals_per_s"] == sorted(got["windows_evals_per_s"])[1]
    assert got["cli_over_evaluate_designs"] == pytest.approx(got["evals_per_s"] / got["evaluate_designs_evals_per_s"])


def test_envelope_rows_report_the_median_round_against_the_target():
    from uavrl.bench import ENVELOPE_BATCH, ENVELOPE_TARGETS_MS, envelope_rows

    (row,) = envelope_rows(["oval"], quick=True)
    rounds = row["rounds_cpu_ms_per_design"]
    assert row["curve"] == "oval" and row["batch"] == ENVELOPE_BATCH and len(rounds) == 3
    assert row["cpu_ms_per_design"] == sorted(rounds)[1] > 0
    assert row["target_ms"] == ENVELOPE_TARGETS_MS["oval"] == 1.0
    assert row["met"] == (row["cpu_ms_per_design"] <= 1.0)
