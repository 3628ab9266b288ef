"""`make bench`: its command line, and (slow) one real quick run."""

import json
import subprocess
import sys

import pytest


def bench(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "uavrl.bench", *args], capture_output=True, text=True)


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
        (c, n, 1, "native") for c in ("spiral", "oval") for n in (101, 41)}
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
    for (c, cond), f in floors.items():
        got = by_curve[c]["evals_per_s" if cond == "quiet" else "busy_evals_per_s"]
        assert f["evals_per_s"] == got and f["met"] == (got >= f["floor_evals_per_s"])
    assert "| spiral | 101 | 0.1 | 1 | native |" in p.stdout and "beside a neighbour" in p.stdout


def test_floors_are_judged_on_the_right_column():
    # check_floors reads the quiet column for 'quiet' and the neighbour's for 'busy', >= the floor
    from uavrl.bench import FLOORS, check_floors

    row = {"curve": "spiral", "grid_n": 101, "dt_s": 0.1, "batch": 1, "backend": "native",
           "evals_per_s": 100.0, "busy_evals_per_s": 49.9}
    out = {f["condition"]: f for f in check_floors([row, {**row, "backend": "torch", "evals_per_s": 1.0}])}
    assert {(c, n, d, b, cond) for c, n, d, b, cond, _ in FLOORS if c == "spiral"} == {
        ("spiral", 101, 0.1, 1, "quiet"), ("spiral", 101, 0.1, 1, "busy")}
    assert out["quiet"]["met"] and out["quiet"]["evals_per_s"] == 100.0 and out["quiet"]["floor_evals_per_s"] == 100.0
    assert not out["busy"]["met"] and out["busy"]["evals_per_s"] == 49.9 and out["busy"]["floor_evals_per_s"] == 50.0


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
