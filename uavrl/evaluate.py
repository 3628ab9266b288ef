"""Evaluate designs: ``python -m uavrl.evaluate curve=spiral curve.k=0.77 curve.zeta=13.4163``.

Evaluates the design in ``curve.*``, or every row of ``designs=FILE.csv`` (a header of the curve's
parameters), at the report resolution (``coverage.*``), in batches that fit the memory limit.
Results stream into the run folder (``hydra.run.dir``, default ``runs/evaluate/<time>_<curve>``)
as each batch finishes, so a stopped run keeps what it computed and ``resume=<run folder>``
finishes it:

* ``results.jsonl``: one JSON object per design, in order (also printed on stdout);
* ``maps/pc.npy``, ``maps/tmax_s.npy``: (designs, n, n) P_c and T_max (s) maps, NaN outside the
  cell (``numpy.load(..., mmap_mode="r")`` reads them without loading all); ``maps/grid.npz``: the
  axes ``x_m``, ``y_m`` and the parameter names;
* ``design_XXX_maps.png`` and ``design_XXX_paths.png`` for the first ``max_plots`` designs;
* ``config.yaml`` (the resolved config) and ``run.json`` (what the run is and its status).

Bad input exits with status 2 and one line on stderr, before any folder is created.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass

import numpy as np
import torch
from omegaconf import DictConfig
from torch import Tensor

from uavrl import app, interrupt
from uavrl.config import settings
from uavrl.designs import load_designs
from uavrl.errors import ConfigError
from uavrl.experiment import CurveConfig, Physics, build_physics
from uavrl.physics import evaluate_designs
from uavrl.physics.coverage import check_resolution, resolve_backend
from uavrl.physics.evaluator import bad_power
from uavrl.resources import (
    Limits,
    Resolution,
    batch_that_fits,
    check_disk,
    check_evaluation,
    check_time,
    resolution_of,
)
from uavrl.runs import RunFolder
from uavrl.settings import setting

RESULTS = "results.jsonl"


@dataclass(frozen=True)
class EvaluateConfig(CurveConfig):
    """``conf/evaluate.yaml``: its own keys (the groups are validated by their own classes)."""

    designs: str | None = setting(None, doc="CSV of designs (header: the curve's parameters)", optional=True)
    max_plots: int = setting(8, doc="PNG figures for at most this many designs", ge=0, integer=True)
    batch: int = setting(16, doc="designs per batched pass (lowered to what limits.memory_gib allows)",
                         ge=1, le=1_000_000, integer=True)


@dataclass
class Plan:
    phys: Physics
    params: Tensor  # (B, D)
    batch: int
    max_plots: int
    limits: Limits
    resolution: Resolution


def check_powers(phys: Physics, params: Tensor, where: str) -> None:
    """Refuse designs whose average power is not finite (cheap: no coverage maps), before computing."""
    for i in range(0, len(params), 4096):
        power = phys.curve.average_power(params[i : i + 4096], phys.energy.method, phys.energy.dt)
        bad = bad_power(power)
        if bad.any():
            j = i + int(torch.nonzero(bad)[0])
            design = ", ".join(f"{n}={float(v):g}" for n, v in zip(phys.curve.param_names, params[j]))
            row = f"{where} row {j + 1}: " if len(params) > 1 else ""
            raise ConfigError(f"{row}design {design}: the average power is {float(power[j - i]):g} W, not a "
                              "finite number; such a design is outside the model's numerical range")


def prepare(cfg: DictConfig) -> Plan:
    """Validate everything and plan the batches (nothing is computed but the designs' powers)."""
    root = settings(EvaluateConfig, cfg, "")
    phys = build_physics(cfg)
    limits = settings(Limits, cfg.limits, "limits")
    params = load_designs(root.designs, phys.curve, default=phys.design) if root.designs is not None else phys.design
    res = resolution_of(phys.curve, phys.coverage, phys.energy, params)
    backend = resolve_backend(phys.coverage.backend, phys.device, phys.scenario.N)
    keys = {"coverage.dt": phys.coverage.dt, "coverage.grid_n": phys.coverage.grid_n, "energy.dt": phys.energy.dt,
            "curve.tau": float(phys.curve.tau_of(params).max())}
    check_evaluation(res, limits, backend, keys)
    check_time(len(params), res, limits, f"evaluating {len(params)} design(s)",
               "use fewer designs or a coarser resolution (coverage.dt, coverage.grid_n)")
    check_resolution(phys.curve, phys.coverage, params=params)
    check_powers(phys, params, f"designs={root.designs!r}")
    batch = batch_that_fits(res, limits, backend, root.batch)
    return Plan(phys, params, batch, root.max_plots, limits, res)


def _maps(folder: RunFolder, plan: Plan, resumed: bool) -> tuple[np.memmap, np.memmap]:
    n = plan.phys.coverage.grid_n
    shape = (len(plan.params), n, n)
    (folder.path / "maps").mkdir(exist_ok=True)
    out = []
    for name in ("pc", "tmax_s"):
        path = folder.file(f"maps/{name}.npy")
        if resumed and path.exists():
            m = np.lib.format.open_memmap(path, mode="r+")
            if m.shape != shape:
                raise ConfigError(f"resume: {path} holds maps of shape {m.shape}, this run needs {shape}")
        else:
            m = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=shape)
        out.append(m)
    return out[0], out[1]


def run(plan: Plan, folder: RunFolder, resumed: bool) -> int:
    """Evaluate the planned designs batch by batch into ``folder``."""
    from tqdm import tqdm

    phys, params = plan.phys, plan.params
    total = len(params)
    n = phys.coverage.grid_n
    check_disk(2 * total * n * n * 8 + 2048 * total, plan.limits, folder.path, f"maps of {total} design(s)",
               "use fewer designs or a smaller coverage.grid_n")
    done = len(folder.read_lines(RESULTS)) if resumed else 0
    folder.keep_lines(RESULTS, done)
    pc_map, tmax_map = _maps(folder, plan, resumed)
    t0 = time.perf_counter()
    with interrupt.deferred(), tqdm(total=total, initial=done, desc="evaluate", unit="design", file=sys.stderr,
                                    disable=total <= 1) as bar:
        for i in range(done, total, plan.batch):
            ev = evaluate_designs(phys.curve, params[i : i + plan.batch], phys.energy, phys.coverage, phys.device)
            ev.check_reportable(where=lambda r, i=i: f"design row {i + r + 1}: " if total > 1 else "")
            k = len(ev)
            pc_map[i : i + k] = ev.cov.as_grid(ev.cov.pc).numpy()
            tmax_map[i : i + k] = ev.cov.as_grid(ev.cov.tmax).numpy()
            pc_map.flush()
            tmax_map.flush()
            lines = [json.dumps(ev.summary(j), allow_nan=False) for j in range(k)]
            folder.append_lines(RESULTS, lines)
            print("\n".join(lines), flush=True)
            bar.update(k)
            interrupt.pause_point("batch")
            if interrupt.requested():
                break
    if len(folder.read_lines(RESULTS)) < total:
        return 0  # interrupted: leaving the deferred block raised; not reached
    _finish(plan, folder, pc_map, tmax_map)
    print(f"{total} design(s) in {time.perf_counter() - t0:.2f} s -> {folder.path}", file=sys.stderr)
    return 0


def _finish(plan: Plan, folder: RunFolder, pc_map: np.ndarray, tmax_map: np.ndarray) -> None:
    from uavrl.plots import plot_maps, plot_paths

    phys = plan.phys
    rho = phys.scenario.rho
    axis = np.linspace(-rho, rho, phys.coverage.grid_n)
    with open(folder.file("maps/grid.npz"), "wb") as fh:
        np.savez(fh, x_m=axis, y_m=axis, param_names=np.array(phys.curve.param_names), params=plan.params.numpy())
    count = min(plan.max_plots, len(plan.params))
    for i in range(count):
        p = plan.params[i].numpy()
        plot_maps(folder.file(f"design_{i:03d}_maps.png"), phys.curve, p, pc_map[i], tmax_map[i])
        plot_paths(folder.file(f"design_{i:03d}_paths.png"), phys.curve, p)


ENTRY = app.Entry("evaluate", prepare, run, may_change=("limits", "max_plots", "batch"), doc=__doc__)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    return app.main(ENTRY, argv)


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.evaluate import main as _main

    sys.exit(_main())
