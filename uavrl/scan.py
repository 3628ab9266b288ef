"""Exhaustive scan of the parameter box: the ground truth TD3/DDPG are judged by.

``python -m uavrl.scan problem=P1 [curve=...] [scan_n=61] [out=FILE.json]`` evaluates an
``scan_n`` x ``scan_n`` grid over ``curve.box`` (ovals: only a <= b) at the *training* resolution
(``env.grid_n``, ``env.dt``) with the problem's objective, in batches through the one physics
path, and writes the optimum (for P4 also the best feasible design) plus an objective heat map PNG.
Takes the same overrides as ``uavrl.train``.
"""

from __future__ import annotations

import dataclasses

import json
import math
import sys
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from uavrl.config import compose
from uavrl.errors import ConfigError, check_range
from uavrl.physics import evaluate_designs


def scan(cfg, n: int) -> dict:
    """Evaluate the grid; return the optimum and the full objective grid."""
    from uavrl.train import build

    phys, problem = build(cfg)
    names = phys.curve.param_names
    lo = [float(cfg.curve.box[k][0]) for k in names]
    hi = [float(cfg.curve.box[k][1]) for k in names]
    axes = [torch.linspace(lo[j], hi[j], n, dtype=torch.float64) for j in range(2)]
    g0, g1 = torch.meshgrid(*axes, indexing="ij")
    params = torch.stack((g0.reshape(-1), g1.reshape(-1)), -1)
    valid = params[:, 0] <= params[:, 1] if phys.curve.name == "oval" else torch.ones(len(params), dtype=torch.bool)
    spec = dataclasses.replace(phys.coverage, grid_n=int(cfg.env.grid_n), dt=float(cfg.env.dt))
    obj = torch.full((len(params),), math.inf, dtype=torch.float64)
    tmax = torch.full_like(obj, math.inf)
    idx = torch.nonzero(valid).reshape(-1)
    for i in tqdm(range(0, len(idx), 64), desc=f"scan {problem.name}/{phys.curve.name}", file=sys.stderr):
        rows = idx[i : i + 64]
        ev = evaluate_designs(phys.curve, params[rows], phys.energy, spec, phys.device)
        obj[rows] = problem.objective(ev)
        tmax[rows] = ev.cov.tmax_worst
    best = int(obj.argmin())
    out = {"problem": problem.name, "curve": phys.curve.name, "scan_n": n, "designs": int(valid.sum()),
           "resolution": {"grid_n": spec.grid_n, "dt_s": spec.dt}, "objective_unit": problem.unit,
           "best": {names[0]: float(params[best, 0]), names[1]: float(params[best, 1]),
                    "objective": float(obj[best]), "tmax_worst_s": float(tmax[best])},
           "best_tmax_worst_s": float(tmax.min())}
    if problem.kind == "energy_outage":
        ok = tmax <= problem.t_th + 1e-9
        out["feasible"] = bool(ok.any())
        if ok.any():
            j = int(torch.where(ok, obj, torch.full_like(obj, math.inf)).argmin())
            out["best_feasible"] = {names[0]: float(params[j, 0]), names[1]: float(params[j, 1]),
                                    "objective": float(obj[j]), "tmax_worst_s": float(tmax[j])}
    return out, obj.reshape(n, n).numpy(), [a.numpy() for a in axes], names


def plot_scan(path: Path, grid: np.ndarray, axes: list[np.ndarray], names: tuple[str, str], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    z = np.where(np.isfinite(grid), grid, np.nan)
    fig, ax = plt.subplots(figsize=(6, 4.8), constrained_layout=True)
    pos = z[np.isfinite(z)]
    norm = matplotlib.colors.LogNorm() if pos.size and pos.min() > 0 and pos.max() / pos.min() > 20 else None
    im = ax.pcolormesh(axes[1], axes[0], z, shading="auto", norm=norm, cmap="viridis")
    i, j = np.unravel_index(np.nanargmin(z), z.shape)
    ax.plot(axes[1][j], axes[0][i], "r*", ms=12, label="scan optimum")
    ax.set_xlabel(names[1])
    ax.set_ylabel(names[0])
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.colorbar(im, ax=ax)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    n, out, rest = 61, None, []
    for a in argv:
        if a.startswith("scan_n="):
            n = a.split("=", 1)[1]
        elif a.startswith("out="):
            out = a.split("=", 1)[1]
        else:
            rest.append(a)
    try:
        n = int(check_range("scan_n", n, low=2, integer=True))
        cfg = compose("train", rest)
        result, grid, axes, names = scan(cfg, n)
    except ConfigError as exc:
        print(f"uavrl.scan: error: {exc}", file=sys.stderr)
        return 2
    path = Path(out or f"runs/scan/{result['problem']}_{result['curve']}.json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    plot_scan(path.with_suffix(".png"), grid, axes, names,
              f"{result['problem']} objective [{result['objective_unit']}] over the box ({n}x{n})")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
