"""Evaluate designs: ``python -m uavrl.evaluate curve=spiral curve.k=0.77 curve.zeta=13.4163``.

Prints one JSON object per design as the last lines of stdout (one line for the design in
``curve.*``, or one per row of ``designs=FILE.csv``, in order). Writes into its run folder
(``hydra.run.dir``, default ``runs/evaluate/<time>_<curve>``): ``config.yaml``, ``results.jsonl``,
``maps.npz`` (P_c and T_max maps on the grid, NaN outside the cell) and, for the first
``max_plots`` designs, ``design_XXX_maps.png`` and ``design_XXX_paths.png``.

Bad input exits with status 2 and one line on stderr; the run folder is only created when the
whole evaluation succeeded.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from tqdm import tqdm

from uavrl.config import Physics, build_physics, compose, load_designs
from uavrl.errors import ConfigError, check_range
from uavrl.physics import Evaluation, evaluate_designs

BATCH = 16  # designs per batched pass; the progress bar advances per pass


def evaluate_all(phys: Physics, params: torch.Tensor, progress: bool = True) -> list[Evaluation]:
    """Evaluate (B, 2) designs in batches of ``BATCH``, with a progress bar on stderr."""
    out = []
    with tqdm(total=len(params), desc="evaluate", unit="design", disable=not progress or len(params) <= 1,
              file=sys.stderr) as bar:
        for i in range(0, len(params), BATCH):
            out.append(evaluate_designs(phys.curve, params[i : i + BATCH], phys.energy, phys.coverage, phys.device))
            bar.update(len(out[-1]))
    return out


def write_outputs(run_dir: Path, cfg_yaml: str, phys: Physics, evals: list[Evaluation], max_plots: int) -> list[dict]:
    """Write every output into ``run_dir`` (which must not exist yet) and return the summaries."""
    from uavrl.plots import plot_maps, plot_paths

    partial = run_dir.with_name(run_dir.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    try:
        (partial / "config.yaml").write_text(cfg_yaml)
        summaries = [e.summary(i) for e in evals for i in range(len(e))]
        with (partial / "results.jsonl").open("w") as fh:
            fh.writelines(json.dumps(s) + "\n" for s in summaries)
        params = torch.cat([e.params for e in evals]).numpy()
        pc = torch.cat([e.cov.as_grid(e.cov.pc) for e in evals]).numpy()
        tmax = torch.cat([e.cov.as_grid(e.cov.tmax) for e in evals]).numpy()
        rho = phys.scenario.rho
        axis = np.linspace(-rho, rho, phys.coverage.grid_n)
        np.savez_compressed(
            partial / "maps.npz", pc=pc, tmax_s=tmax, x_m=axis, y_m=axis, params=params,
            param_names=np.array(phys.curve.param_names), avg_power_w=np.array([s["avg_power_w"] for s in summaries]),
        )
        for i in tqdm(range(min(max_plots, len(params))), desc="plots", file=sys.stderr,
                      disable=min(max_plots, len(params)) <= 1):
            plot_maps(partial / f"design_{i:03d}_maps.png", phys.curve, params[i], pc[i], tmax[i])
            plot_paths(partial / f"design_{i:03d}_paths.png", phys.curve, params[i])
        partial.rename(run_dir)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return summaries


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    argv = sys.argv[1:] if argv is None else argv
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__)
        return 0
    try:
        cfg = compose("evaluate", argv, return_hydra_config=True)
        run_dir = Path(str(cfg.hydra.run.dir))
        OmegaConf.set_struct(cfg, False)
        del cfg["hydra"]
        phys = build_physics(cfg)
        max_plots = int(check_range("max_plots", cfg.max_plots, low=0, integer=True))
        params = load_designs(cfg.designs, phys.curve) if cfg.designs is not None else phys.params
        if run_dir.exists():
            raise ConfigError(f"hydra.run.dir={str(run_dir)!r} exists already: choose a new folder")
    except ConfigError as exc:
        print(f"uavrl.evaluate: error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    evals = evaluate_all(phys, params)
    elapsed = time.perf_counter() - t0
    summaries = write_outputs(run_dir, OmegaConf.to_yaml(cfg, resolve=True), phys, evals, max_plots)
    print(f"run folder: {run_dir}  ({len(summaries)} design(s) in {elapsed:.2f} s)")
    for s in summaries:
        print(json.dumps(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
