"""Agents against the exhaustive scan: ``python -m uavrl.quality [RUNS_DIR]`` (default runs/quality).

Expects ``RUNS_DIR/scan/<problem>.json`` from ``uavrl.scan`` and ``RUNS_DIR/train/*/result.json``
from ``uavrl.train -m problem=... seed=...``; prints a Markdown table comparing, at the training
resolution, each run's best objective with the scan's optimum (energy: relative gap; outage:
difference in s), and the best design's full evaluation at the report resolution.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def table(root: Path) -> str:
    scans = {p.stem: json.loads(p.read_text()) for p in sorted((root / "scan").glob("*.json"))}
    runs: dict[str, list[dict]] = defaultdict(list)
    for p in sorted((root / "train").glob("*/result.json")):
        r = json.loads(p.read_text())
        runs[r["problem"]].append(r)
    lines = ["| problem | curve | scan optimum (training res.) | agent best per seed (training res.) | gap to scan | "
             "agent best at report res. (P W, worst T_max s) | evaluations, wall time per run |",
             "|---|---|---|---|---|---|---|"]
    for prob, rs in sorted(runs.items()):
        rs.sort(key=lambda r: r["seed"])
        sc = scans.get(prob)
        unit = rs[0]["objective_unit"]
        names = [k for k in rs[0]["best"] if k in ("k", "zeta", "a", "b")]
        got = [r["best_training_objective"] for r in rs]
        if sc is None:
            ref, gap = "not scanned", "-"
        else:
            opt = sc.get("best_feasible", sc["best"]) if prob == "P4" else sc["best"]
            ref = f"{_fmt(opt['objective'])} {unit} at " + ", ".join(f"{n}={_fmt(opt[n])}" for n in names)
            if prob == "P4" and not sc.get("feasible", True):
                ref = f"no design with T_max <= T_th (best worst T_max {_fmt(sc['best_tmax_worst_s'])} s); " + ref
            if unit == "W":
                gap = ", ".join(f"{100 * (g - opt['objective']) / opt['objective'] + 0.0:+.3f} %" for g in got)
            else:
                gap = ", ".join(f"{g - opt['objective']:+.3g} s" for g in got)
        seeds = ", ".join(f"s{r['seed']}: {_fmt(g)}" + ("" if r.get("feasible", True) or prob != "P4" else " (infeasible)")
                          for r, g in zip(rs, got))
        rep = "; ".join(f"{_fmt(r['best']['avg_power_w'])}, {_fmt(r['best']['tmax_worst_s'])}" for r in rs)
        cost = "; ".join(f"{r['evaluations']}, {r['wall_time_s']:.0f} s" for r in rs)
        lines.append(f"| {prob} | {rs[0]['curve']} | {ref} | {seeds} | {gap} | {rep} | {cost} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = Path(argv[0] if argv else "runs/quality")
    if not (root / "train").is_dir():
        print(f"uavrl.quality: error: {root}/train: no such folder (run uavrl.train -m ... first)", file=sys.stderr)
        return 2
    print(table(root))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
