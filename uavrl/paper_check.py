"""Compare the paper's Tables 2-5 with our physics under each convention.

``python -m uavrl.paper_check [--grid 101] [--dt 0.1]`` prints a Markdown table: for every design
the paper reports, its average power (W) and worst T_max (s) next to ours for each energy method
and each trajectory convention. The paper's numbers live in ``uavrl/data/paper_tables.csv``.
"""

from __future__ import annotations

import argparse
import csv
from importlib import resources

import torch

from uavrl.physics import CoverageSpec, Scenario, average_power, coverage, make_curve
from uavrl.physics.energy import METHODS

CONVENTIONS = {
    "spiral": [{"wrap": w} for w in ("period4", "period2", "sawtooth")],
    "oval": [{"schedule": s, "traverse": t} for s in ("delay", "rotate", "both") for t in ("continuous", "jump")],
}


def paper_rows() -> list[dict]:
    """The paper's reported designs and values (Tables 2-5)."""
    text = resources.files("uavrl.data").joinpath("paper_tables.csv").read_text()
    return list(csv.DictReader(text.splitlines()))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grid", type=int, default=101)
    ap.add_argument("--dt", type=float, default=0.1)
    ap.add_argument("--energy-dt", type=float, default=1.0)
    a = ap.parse_args(argv)
    s = Scenario()
    spec = CoverageSpec(grid_n=a.grid, dt=a.dt)
    print(f"grid {a.grid}, coverage dt {a.dt} s, energy dt {a.energy_dt} s, window tau\n")
    print("| table | problem | design | paper P (W) | ours P (W) by method | paper T_max (s) | ours worst T_max (s) by convention |")
    print("|---|---|---|---|---|---|---|")
    for r in paper_rows():
        name = r["curve"]
        p = torch.tensor([[float(r["p1"]), float(r["p2"])]], dtype=torch.float64)
        c0 = make_curve(name, s)
        powers = ", ".join(f"{m} {float(average_power(c0, p, m, a.energy_dt)):.1f}" for m in METHODS[name])
        tm = []
        for opts in CONVENTIONS[name]:
            res = coverage(make_curve(name, s, **opts), p, spec)
            tm.append(f"{'/'.join(opts.values())} {float(res.tmax_worst[0]):g}")
        design = ", ".join(f"{n}={float(v):g}" for n, v in zip(c0.param_names, p[0]))
        print(f"| {r['table']} | {r['problem']} | {design} | {r['power_w']} | {powers} | {r['tmax_s']} | {'; '.join(tm)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
