"""The real entry point, run as a user would: ``python -m uavrl.evaluate``."""

import json

import numpy as np
import pytest
from helpers import refused

from uavrl.physics import user_grid

SMALL = ["coverage.grid_n=21", "coverage.dt=2.0", "max_plots=1"]
KEYS = {
    "avg_power_w",
    "tmax_worst_s",
    "coverage_min",
    "coverage_mean",
    "hole_fraction",
    "coverage_radius_m",
    "grid_points",
    "conventions",
}


def run(args, tmp_path, name="run"):
    out = tmp_path / name
    from helpers import uavrl

    return uavrl("evaluate", f"hydra.run.dir={out}", *args, cwd=tmp_path), out


@pytest.mark.parametrize(
    "args",
    [
        ["curve=spiral", "curve.k=0.77", "curve.zeta=13.4163"],
        ["curve=oval", "curve.a=2510", "curve.b=4000", "curve.schedule=both", "energy.method=eq16"],
    ],
)
def test_single_design(tmp_path, args):
    p, out = run([*args, *SMALL], tmp_path)
    assert p.returncode == 0, p.stderr
    last = json.loads(p.stdout.strip().splitlines()[-1])
    assert KEYS <= last.keys()
    assert last["grid_points"] == int(user_grid(4000.0, 21)[1].sum()) and last["coverage_radius_m"] == pytest.approx(
        3124.48, abs=0.01
    )
    for f in (
        "config.yaml",
        "run.json",
        "results.jsonl",
        "maps/pc.npy",
        "maps/tmax_s.npy",
        "maps/grid.npz",
        "design_000_maps.png",
        "design_000_paths.png",
    ):
        assert (out / f).is_file(), f
    pc, tmax = np.load(out / "maps/pc.npy"), np.load(out / "maps/tmax_s.npy")
    assert pc.shape == (1, 21, 21) and np.isnan(pc[0, 0, 0])
    assert np.nanmax(tmax) == last["tmax_worst_s"]
    assert json.loads((out / "run.json").read_text())["status"] == "done"


def test_designs_csv_in_order_and_equal_to_single_runs(tmp_path):
    csv = tmp_path / "d.csv"
    csv.write_text("zeta,k\n13.4163,0.77\n30,0.5\n0,1\n")  # columns in any order
    p, _ = run([f"designs={csv}", *SMALL], tmp_path, "batch")
    assert p.returncode == 0, p.stderr
    rows = [json.loads(x) for x in p.stdout.strip().splitlines()[-3:]]
    assert [(r["k"], r["zeta"]) for r in rows] == [(0.77, 13.4163), (0.5, 30.0), (1.0, 0.0)]
    q, _ = run(["curve.k=0.5", "curve.zeta=30", *SMALL], tmp_path, "single")
    single = json.loads(q.stdout.strip().splitlines()[-1])
    assert rows[1] == single


@pytest.mark.parametrize(
    "args,needle",
    [
        (["curve.k=0"], "curve.k=0 is out of range: allowed > 0"),
        (["curve.zeta=-1"], "curve.zeta=-1 is out of range"),
        (["curve=oval", "curve.a=-5"], "curve.a=-5 is out of range"),
        (["curve=oval", "curve.a=3000", "curve.b=2000"], "curve.a=3000 > curve.b=2000"),
        (["curve=oval", "curve.b=4001"], "curve.b=4001 is out of range"),
        (["curve.tau=0"], "curve.tau=0 is out of range"),
        (["scenario.N=0"], "scenario.N=0 is out of range"),
        (["coverage.dt=0"], "coverage.dt=0 is out of range"),
        (["energy.dt=0"], "energy.dt=0 is out of range"),
        (["curve.wrap=loop"], "curve.wrap='loop' is not a known option"),
        (["coverage.window=forever"], "coverage.window='forever' is not a known option"),
        (["coverage.backend=fast"], "coverage.backend='fast' is not a known option"),
        (["curve=ellipse"], "unknown option curve=ellipse: allowed formation, fourier, oval, spiral"),
        (["curve.kk=1"], "unknown config key 'curve.kk'"),
        (["energy.method=eq16"], "energy.method (curve=spiral)='eq16' is not a known option"),
        (["+foo=1"], "unknown config key 'foo'"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, args, needle):
    p, out = run(args, tmp_path)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
    assert "Traceback" not in p.stderr and not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "content,needle",
    [
        ("k,z\n1,2\n", "has columns k,z: allowed k,zeta"),
        ("k,zeta\n1,abc\n", "line 2 column zeta: 'abc' is not a number"),
        ("k,zeta\n1\n", "line 2: expected 2 values, got 1"),
        ("k,zeta\n1,2\n-1,3\n", "line 3: curve.k=-1 is out of range"),
        ("k,zeta\n\n\n1,2\n\n-1,3\n", "line 6: curve.k=-1 is out of range"),  # blank lines counted
        ("k,zeta\n1_3,2\n", "line 2 column k: '1_3' is not a number"),
        ("k,zeta\nnan,2\n", "line 2 column k: 'nan' is not a number"),
        ("", "is empty"),
    ],
)
def test_malformed_csv(tmp_path, content, needle):
    csv = tmp_path / "bad.csv"
    csv.write_text(content)
    p, out = run([f"designs={csv}"], tmp_path)
    refused(p, "evaluate", needle)
    assert not out.exists()
