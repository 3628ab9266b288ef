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
    assert "| spiral | 101 | 0.1 | 1 | native |" in p.stdout
