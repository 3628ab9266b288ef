"""Evaluate designs: ``python -m uavrl.evaluate curve=spiral curve.k=0.77 curve.zeta=13.4163``.

Evaluates the design in ``curve.*``, or every row of ``designs=FILE.csv`` (a header of the curve's
parameters), at the report resolution (``coverage.*``), in batches that fit the memory limit.
Results stream into the run folder (``hydra.run.dir``, default ``runs/evaluate/<time>_<curve>``)
as each batch finishes, so a stopped run keeps what it computed and ``resume=<run folder>``
finishes it:

* ``results.jsonl``: one JSON object per design, in order (also printed on stdout);
* ``maps/pc.npy``, ``maps/tmax_s.npy``: (designs, n, n) P_c and T_max (s) maps, NaN outside the
  cell and everywhere for a design not computed yet (a row of ``results.jsonl`` is written only
  after its maps); ``numpy.load(..., mmap_mode="r")`` reads them without loading all;
  ``maps/grid.npz``: the axes ``x_m``, ``y_m`` and the parameter names;
* ``design_XXX_maps.png`` and ``design_XXX_paths.png`` for the first ``max_plots`` designs;
* ``config.yaml`` (the resolved config) and ``run.json`` (what the run is and its status).

With a problem (``case=<name>``, conf/case/, which also sets the family, the scenario and the curve
settings; or ``problem=<name>``) each row also holds ``problem``: the problem's verdict on the
design, as the problem itself scores it (:meth:`uavrl.problems.Problem.score`): its settings
(:meth:`~uavrl.problems.Problem.describe`), ``objective`` in its ``objective_unit``, ``feasible``
(its constraint, e.g. P4's cap T_th on the worst T_max, and binding flight limits) and its other
scores; stderr says how many designs are feasible and which is best by the problem's order.

Bad input exits with status 2 and one line on stderr, before any folder is created.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from omegaconf import DictConfig

from uavrl.core import interrupt
from uavrl.shell import app
from uavrl.configuration.config import settings
from uavrl.configuration.designs import load_designs
from uavrl.core.errors import ConfigError
from uavrl.configuration.experiment import Physics, build_physics
from uavrl.core.lazy import lazy_import
from uavrl.physics import evaluate_designs
from uavrl.physics.coverage import check_resolution, resolve_backend, sample_times
from uavrl.physics.flight import check_flight_dt, check_within_limits
from uavrl.physics.evaluator import bad_power
from uavrl.shell.resources import (
    FIGURE_BYTES,
    RUN_FILES_BYTES,
    Limits,
    Outputs,
    Resolution,
    batch_that_fits,
    check_evaluation,
    check_time,
    resolution_of,
)
from uavrl.shell.runs import RunFolder, link_error, open_nofollow, refuse_link
from uavrl.core.settings import setting
from uavrl.reporting.verdicts import PosedConfig, posed_problem, verdict, verdict_line

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

    from uavrl.problems import Problem, Scores

RESULTS = "results.jsonl"


@dataclass(frozen=True)
class EvaluateConfig(PosedConfig):
    """``conf/evaluate.yaml``: its own keys (the groups are validated by their own classes)."""

    designs: str | None = setting(None, doc="CSV of designs (header: the curve's parameters)", optional=True)
    max_plots: int = setting(8, doc="PNG figures for at most this many designs", ge=0, integer=True)
    batch: int = setting(
        16, doc="designs per batched pass (lowered to what limits.memory_gib allows)", ge=1, le=1_000_000, integer=True
    )


@dataclass
class Job:
    phys: Physics
    params: Tensor  # (B, D)
    batch: int
    max_plots: int
    limits: Limits
    resolution: Resolution
    problem: Problem | None = None
    """The problem posed (``case=``, ``problem=``): each row gets its verdict; None: none posed."""
    label: str = ""
    """What the summary line calls the case (its label), if any."""


POSITION_CHECKS = 10_000
"""Sample times (evenly spread over the report's) at which every design's positions must be finite
before anything is computed."""


def check_powers(phys: Physics, params: Tensor, where: str) -> None:
    """Refuse designs whose average power or UAV positions (at the report's sample times) are not
    finite (cheap: no coverage maps), before computing (small ops: on the hot path's thread policy)."""
    from uavrl.physics.threads import torch_threads, torch_threads_for

    times, _ = sample_times(phys.curve, phys.coverage)
    times = times[:: max(1, len(times) // POSITION_CHECKS)]  # (the maps of a NaN missed here are NaN: refused)
    chunk = max(1, min(4096, 2**22 // (phys.scenario.N * len(times))))
    with torch_threads(torch_threads_for(chunk * phys.scenario.N * len(times), torch.get_num_threads())):
        _check_chunks(phys, params, where, times, chunk)


def _check_chunks(phys: Physics, params: Tensor, where: str, times: Tensor, chunk: int) -> None:
    for i in range(0, len(params), chunk):
        power = phys.curve.average_power(params[i : i + chunk], phys.energy.method, phys.energy.dt)
        lost = ~torch.isfinite(phys.curve.positions(params[i : i + chunk], times)).flatten(1).all(-1)
        bad = bad_power(power) | lost
        if bad.any():
            j = i + int(torch.nonzero(bad)[0])
            design = ", ".join(f"{n}={float(v):g}" for n, v in zip(phys.curve.param_names, params[j]))
            row = f"{where} row {j + 1}: " if len(params) > 1 else ""
            what = (
                f"the UAV positions (coverage.dt {phys.coverage.dt:g} s samples) are not all finite"
                if lost[j - i]
                else f"the average power is {float(power[j - i]):g} W, not a finite number"
            )
            raise ConfigError(f"{row}design {design}: {what}; such a design is outside the model's numerical range")


def prepare(cfg: DictConfig) -> Job:
    """Validate everything and plan the batches (nothing is computed but the designs' powers)."""
    root = settings(EvaluateConfig, cfg, "")
    phys = build_physics(cfg)
    problem = posed_problem(cfg)
    limits = settings(Limits, cfg.limits, "limits")
    params = load_designs(root.designs, phys.curve, default=phys.design) if root.designs is not None else phys.design
    res = resolution_of(phys.curve, phys.coverage, phys.energy, params)
    backend = resolve_backend(phys.coverage.backend, phys.device, phys.scenario.N)
    longest = float(phys.curve.tau_of(params).max())
    keys = {
        "coverage.dt": phys.coverage.dt,
        "coverage.grid_n": phys.coverage.grid_n,
        "energy.dt": phys.energy.dt,
        "curve.tau": longest,
    }
    # a designs file's own tau column, not curve.tau, sets the longest period where they differ
    file_tau = root.designs is not None and longest != float(phys.curve.tau_of(phys.design).max())
    names = {"curve.tau": f"the tau of designs={root.designs}"} if file_tau else None
    check_evaluation(res, limits, backend, keys, names=names)
    check_time(
        len(params),
        res,
        limits,
        f"evaluating {len(params)} design(s)",
        "use fewer designs or a coarser resolution (coverage.dt, coverage.grid_n)",
    )
    check_resolution(phys.curve, phys.coverage, params=params)
    check_flight_dt(phys.curve, phys.flight, params)
    if root.designs is None and cfg.flight.get("enforce") is True:  # (a file's rows report their envelope)
        check_within_limits(phys.curve, params, phys.flight)
    check_powers(phys, params, f"designs={root.designs!r}")
    batch = batch_that_fits(res, limits, backend, root.batch)
    label = f"{root.case.label or root.case.name}: " if root.case is not None else ""
    return Job(phys, params, batch, root.max_plots, limits, res, problem, label)


MAPS = ("pc", "tmax_s")


def _kept_map(path: Path, shape: tuple[int, ...], mode: str) -> np.memmap:
    """A kept map file, checked: a header numpy reads, float64, ``shape`` (ConfigError, one line)."""
    refuse_link(path)
    try:
        m = np.lib.format.open_memmap(path, mode=mode)
    except (ValueError, OSError, EOFError) as e:
        why = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ConfigError(
            f"resume: {path} is not a map file ({why}): delete it to compute the maps (and {RESULTS}) again"
        ) from None
    if m.dtype != np.float64 or m.shape != shape:
        raise ConfigError(
            f"resume: {path} holds {m.dtype} maps of shape {m.shape}, this run needs float64 of shape "
            f"{shape}: delete it to compute the maps (and {RESULTS}) again"
        )
    return m


def _shape(job: Job) -> tuple[int, int, int]:
    n = job.phys.coverage.grid_n
    return (len(job.params), n, n)


def check_kept(job: Job, folder: RunFolder) -> None:
    """Refuse, before anything is written, a resumed run whose kept maps are damaged."""
    for name in MAPS:
        path = folder.file(f"maps/{name}.npy")
        if os.path.lexists(path):
            _kept_map(path, _shape(job), "r")


def _maps(folder: RunFolder, job: Job, resumed: bool) -> tuple[np.memmap, np.memmap]:
    """The (designs, n, n) float64 map files, created NaN-filled (a row not yet computed reads NaN
    everywhere); on resume, the kept ones after checking their header, dtype and shape."""
    shape = _shape(job)
    maps = folder.file("maps")
    if os.path.islink(maps):
        raise link_error(maps)
    maps.mkdir(exist_ok=True)
    out = []
    for name in MAPS:
        path = folder.file(f"maps/{name}.npy")
        refuse_link(path)
        if resumed and path.exists():
            m = _kept_map(path, shape, "r+")
        else:
            m = _nan_map(path, shape)
        out.append(m)
    return out[0], out[1]


def _nan_map(path: Path, shape: tuple[int, int, int]) -> np.memmap:
    """A new float64 .npy map file of ``shape``, NaN everywhere, open for writing. The NaN rows are
    written through the file (a few times faster than through the mapping, whose every page would
    fault on its first touch), then flushed before the mapping opens."""
    header = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=shape)  # (a sparse file)
    offset = header.offset
    del header
    row = np.full(shape[1:], np.nan, dtype=np.float64).tobytes()
    with os.fdopen(open_nofollow(path, os.O_WRONLY), "wb") as f:
        f.seek(offset)
        for _ in range(shape[0]):
            f.write(row)
        f.flush()
        os.fsync(f.fileno())
    return np.lib.format.open_memmap(path, mode="r+")


def mapped_rows(pc_map: np.ndarray, tmax_map: np.ndarray, rows: int) -> int:
    """How many of the first ``rows`` designs have their maps written (a computed map holds finite
    numbers inside the cell; an unwritten one is NaN everywhere)."""
    for i in range(rows):
        if not (np.isfinite(pc_map[i]).any() and np.isfinite(tmax_map[i]).any()):
            return i
    return rows


def run(job: Job, folder: RunFolder, resumed: bool) -> int:
    """Evaluate the planned designs batch by batch into ``folder``."""
    from uavrl.shell.estimates import say_if_long
    from uavrl.physics.threads import torch_threads, torch_threads_for
    from uavrl.core.progress import progress_bar

    phys, params = job.phys, job.params
    total = len(params)
    pc_map, tmax_map = _maps(folder, job, resumed)
    done = mapped_rows(pc_map, tmax_map, min(total, len(folder.read_lines(RESULTS)))) if resumed else 0
    folder.keep_lines(RESULTS, done)  # a row is kept only with its maps
    say_if_long("uavrl.evaluate", total - done, job.resolution)
    t0, below = time.perf_counter(), 0
    flight = _Envelopes(job)
    # a batch's rows are written only when it is done (its maps first): a signal abandons it (uavrl.core.stop)
    with (
        interrupt.deferred(abandon=True),
        progress_bar(total=total, initial=done, desc="evaluate", unit="design", disable=total <= 1) as bar,
    ):
        for i in range(done, total, job.batch):
            ev = evaluate_designs(
                phys.curve, params[i : i + job.batch], phys.energy, phys.coverage, phys.device, phys.flight
            )
            k = len(ev)
            if not phys.flight.enforce:  # (enforced, each batch reads its own for its feasibility)
                ev.given_envelope(flight.rows(i, i + k))
            # the batch's checks, maps and rows: small ops, on the hot path's thread policy
            with torch_threads(torch_threads_for(k * ev.cov.pc.shape[-1], torch.get_num_threads())):
                # a reading below the level-flight floor (spiral leg) is reported, flagged below_level_flight_floor
                ev.check_reportable(where=lambda r, i=i: f"design row {i + r + 1}: " if total > 1 else "", floor=False)
                below += int(ev.below_floor().sum())
                pc_map[i : i + k] = ev.cov.as_grid(ev.cov.pc).numpy()
                tmax_map[i : i + k] = ev.cov.as_grid(ev.cov.tmax).numpy()
                pc_map.flush()  # the maps reach the disk before the rows that report them
                tmax_map.flush()
                scores = None if job.problem is None else job.problem.score(ev)
                lines = [json.dumps(_row(ev, job.problem, scores, j), allow_nan=False) for j in range(k)]
            folder.append_lines(RESULTS, lines)
            print("\n".join(lines), flush=True)
            bar.update(k)
            interrupt.pause_point("batch")
            if interrupt.requested():
                break
    if len(folder.read_lines(RESULTS)) < total:
        return 0  # interrupted: leaving the deferred block raised; not reached
    _finish(job, folder, pc_map, tmax_map)
    if below:
        print(
            f"uavrl.evaluate: note: {below} design(s) average below the level-flight floor "
            f"{phys.scenario.level_flight_min_power:.2f} W (flagged below_level_flight_floor): "
            f"energy.method={phys.energy.method} is no closed flight's average, never a result (docs/conventions.md)",
            file=sys.stderr,
        )
    if job.problem is not None:
        rows = [json.loads(r) for r in folder.read_lines(RESULTS)]
        print(f"uavrl.evaluate: {verdict_line(job.problem, rows, job.label)}", file=sys.stderr)
    print(f"{total} design(s) in {time.perf_counter() - t0:.2f} s -> {folder.path}", file=sys.stderr)
    return 0


def _row(ev: Any, problem: Problem | None, scores: Scores | None, j: int) -> dict[str, Any]:
    """Design ``j``'s row of results.jsonl: its summary and, with a problem, its verdict (``problem``,
    from the batch's ``scores`` under it)."""
    row = ev.summary(j)
    if problem is not None and scores is not None:
        row["problem"] = verdict(problem, scores, j, row)
    return row


ENVELOPE_ROWS = 256
"""Designs whose flight envelope is computed together where the family names its corners (the
searched envelope's passes cost per pass, not per design; a few thousand samples a design, a few
MB), however small the coverage batch; a family read at every sample gets each batch's own."""


class _Envelopes:
    """The flight envelope of a run's designs, :data:`ENVELOPE_ROWS` at a time as the batches reach them."""

    def __init__(self, job: Job) -> None:
        phys = job.phys
        self.job, self.start, self.env = job, 0, None
        self.ahead = ENVELOPE_ROWS if phys.curve.flight_corners(job.params[:1]) is not None else 1

    def rows(self, start: int, stop: int) -> dict:
        """The envelope of designs ``start`` .. ``stop`` - 1 (or why there is none)."""
        from uavrl.physics.evaluator import envelope_or_why
        from uavrl.physics.flight import envelope_rows

        if self.env is not None and "unavailable" in self.env:
            return self.env
        if self.env is None or not (self.start <= start and stop <= self.start + len(self.env["period_s"])):
            self.start = start
            chunk = self.job.params[start : max(stop, start + self.ahead)]
            self.env = envelope_or_why(self.job.phys.curve, chunk, self.job.phys.flight)
        return envelope_rows(self.env, start - self.start, stop - self.start)


def _finish(job: Job, folder: RunFolder, pc_map: np.ndarray, tmax_map: np.ndarray) -> None:
    phys = job.phys
    rho = phys.scenario.rho
    axis = np.linspace(-rho, rho, phys.coverage.grid_n)
    folder.write_npz(
        "maps/grid.npz", x_m=axis, y_m=axis, param_names=np.array(phys.curve.param_names), params=job.params.numpy()
    )
    count = min(job.max_plots, len(job.params))
    if not count:
        return  # (matplotlib is imported only to plot)
    from uavrl.reporting.plots import map_facts, plot_maps, plot_paths

    rows = folder.read_lines(RESULTS)
    for i in range(count):
        p = job.params[i].numpy()
        row = json.loads(rows[i])
        verdict_of = row.get("problem")  # (no problem posed: feasibility not judged)
        record = row if verdict_of is None else {**row, "feasible": verdict_of["feasible"]}
        facts = map_facts(phys.curve, phys.coverage, p, record, verdict_of)
        plot_maps(folder.file(f"design_{i:03d}_maps.png"), phys.curve, p, pc_map[i], tmax_map[i], facts)
        plot_paths(folder.file(f"design_{i:03d}_paths.png"), phys.curve, p)


def outputs(job: Job) -> Outputs:
    """Maps (two float64 grids a design), results rows, two figures per plotted design, the run's files."""
    total, n = len(job.params), job.phys.coverage.grid_n
    figures = 2 * min(job.max_plots, total) * FIGURE_BYTES
    return Outputs(
        2 * total * n * n * 8 + 2048 * total + figures + RUN_FILES_BYTES,
        job.limits,
        f"maps of {total} design(s) and {2 * min(job.max_plots, total)} figure(s)",
        "use fewer designs, a smaller coverage.grid_n or max_plots",
        2 * min(job.max_plots, total),
    )


ENTRY = app.Entry(
    "evaluate",
    prepare,
    run,
    may_change=("limits", "max_plots", "batch"),
    doc=__doc__,
    check_kept=check_kept,
    inputs=lambda cfg: {"designs": cfg.get("designs")},
    outputs=(RESULTS, "maps/pc.npy", "maps/tmax_s.npy", "maps/grid.npz"),
    writes=outputs,
    sections=("problem", "limits"),
)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    return app.main(ENTRY, argv)


if __name__ == "__main__":  # run the importable module, so its classes are the ones the schemas name
    from uavrl.evaluate import main as _main

    sys.exit(_main())
