"""Benchmarks: ``python -m uavrl.bench [--quick] [--out DIR]`` (``make bench``) -> ``<run folder>/bench.json``.

* Full evaluations per second (average power + P_c and T_max maps) through
  :func:`uavrl.physics.evaluate_designs`, the path every caller uses, for each (grid, dt, batch)
  setting and both curve families; the brute-force NumPy reference (:mod:`uavrl.physics.reference`) is timed
  in the same run. Each setting runs in its own process so its peak memory (max RSS) is its own.
* Every setting quiet and beside a busy neighbour (one CPU-bound process the bench starts itself,
  as on a shared workstation or beside another sweep job), under the hot path's thread policy
  (:mod:`uavrl.physics.threads`) and under the fixed policy it replaced (torch's own thread count,
  the kernel on every allowed core), so a regression under contention shows.
  The floors of docs/performance.md are checked in both columns (``floors`` in bench.json).
* Evaluations per second with every UAV on one channel (the SINR rule, :data:`SINR_SETTINGS`),
  quiet, against the floors of :data:`SINR_FLOORS` (``sinr`` in bench.json).
* Evaluations per second of the free-form family (``curve=fourier``, D = 71) through the same
  evaluator and kernel (:data:`FREE_FORM_SETTINGS`), quiet, against :data:`FREE_FORM_FLOORS`
  (``free_form`` in bench.json).
* Evaluations per second of designs drawn uniformly over each family's whole search box
  (:data:`BOX_SETTINGS`; the floors' designs stay within +-JITTER of the default), quiet, with the
  NumPy reference timed on the same designs (``box`` in bench.json).
* The command line over a designs file (``python -m uavrl.evaluate designs=FILE``, box designs,
  maps and rows written, no figures; the run's own figure, start-up apart) against
  :func:`~uavrl.physics.evaluate_designs` on the same designs at the same batch, windows in turn
  (:data:`CLI_SETTINGS`), with the reference's rate (``cli`` in bench.json).
* Gradient updates per second of the agents' update step (TD3, Table 1 sizes), eager and wrapped in
  ``torch.compile`` (``compile.enabled``), compile time apart.

Writes into a run folder (default ``runs/bench/<time>``; ``--out DIR`` must be new or empty).
SIGINT / SIGTERM end the worker process of the setting being timed, remove the unfinished run folder
(a benchmark is not resumable: timings of two sessions do not mix) and exit with status 130 / 143.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NoReturn

from uavrl.core import interrupt
from uavrl.core.errors import ConfigError, check_choice
from uavrl.core.lazy import lazy_import
from uavrl.shell.runs import RunFolder

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)

SETTINGS = [  # (grid_n, dt_s, batch)
    (101, 0.1, 1),
    (101, 0.1, 16),
    (101, 0.1, 64),
    (41, 1.0, 1),
    (41, 1.0, 16),
    (41, 1.0, 64),
]
JITTER = 0.2
"""The batch's designs: each searched parameter of the family's default design (``conf/curve/<name>.yaml``)
moved uniformly within +-JITTER of its search box's width, then projected into the box."""
POLICIES = ("measured", "fixed")
"""``measured``: the hot path's thread policy; ``fixed``: torch's own thread count and the kernel on
every allowed core (the policy before it), timed for comparison."""
FLOORS = [  # (grid_n, dt_s, batch, condition, evals/s) for every family timed: docs/performance.md
    (101, 0.1, 1, "quiet", 100.0),
    (101, 0.1, 1, "busy", 50.0),
]
FLOOR_ROUNDS = 3
"""Timing windows of each variant for the floors' settings, taken in turn (measured quiet, measured
busy, fixed quiet, fixed busy, then again): each column reports its median window (the rates of all
in ``windows_evals_per_s``), so one slow minute of a shared machine decides no floor."""


def median_window(windows: list[dict]) -> dict:
    """The window of median rate among ``windows`` (worker results; the lower middle of an even count)."""
    return sorted(windows, key=lambda w: w["evals_per_s"])[(len(windows) - 1) // 2]


SINR_SETTINGS = [  # (grid_n, dt_s, batch, backends) with every UAV on one channel (scenario.channels)
    (41, 1.0, 64, ("native", "torch")),
    (101, 0.1, 16, ("native",)),
]
"""Shared-channel settings timed quiet (``--quick``: the first only). The torch path is exact per
sample (about 0.1 evaluations/s at the report resolution here), so it is timed at (41, 1 s) only."""
SINR_FLOORS = {(41, 1.0, 64): 300.0, (101, 0.1, 16): 50.0}
"""Evaluations/s the native backend should reach with full reuse (issue floors, docs/performance.md)."""
PROXIMITY_SETTINGS = [(41, 1.0, 64), (101, 0.1, 16)]
"""Channels by proximity (``scenario.assignment=proximity``, K = 2 channels for five UAVs) timed
quiet on the native backend (``--quick``: the first only); no floor."""
PROXIMITY_CHANNELS = (0, 1, 0, 1, 0)
"""The bench's K = 2 channels (round robin), given out by proximity at every sample."""
FREE_FORM_SETTINGS = [("fourier", 41, 1.0, 64), ("fourier", 101, 0.1, 16)]
"""The free-form family (``curve=fourier``, N = 5, K = 3: 71 parameters) timed quiet through the same
evaluator and kernel (``--quick``: the first only)."""
FREE_FORM_FLOORS = {(41, 1.0, 64): 1000.0}
"""Evaluations/s the free-form family should reach, as the paper's families do (docs/performance.md)."""
BOX_SETTINGS = [(101, 0.1, 16)]
"""(grid_n, dt_s, batch) of the box-random designs' rows, for every family timed."""
CLI_SETTINGS = [(101, 0.1, 16), (101, 50.0, 16)]
"""(grid_n, dt_s, batch) of the command line's rows over a designs file, for every family timed
(``--quick``: the first family at the first setting only)."""
ENVELOPE_TARGETS_MS = {"spiral": 1.0, "oval": 1.0, "fourier": 5.0, "formation": 5.0}
"""CPU ms a design the flight envelope may take (``flight.dt`` = 0.1 s, box designs, one torch thread) at
:data:`ENVELOPE_BATCH` (the command line's batch, ``uavrl.evaluate.ENVELOPE_ROWS``): docs/performance.md."""
ENVELOPE_BATCH = 256
ENVELOPE_ROUNDS = 3

CLI_DESIGNS = 64
"""Designs in the command line's file (box-random, :func:`_designs` ``spread="box"``)."""
NEIGHBOUR_LIFETIME_S = 900.0
"""The neighbour process ends by itself after this long, or as soon as the bench that started it is gone."""
REPO = Path(__file__).resolve().parent.parent


def _rss_mb() -> float:
    """This process's peak resident set in MB: Linux's VmHWM, which starts afresh at exec. (The
    rusage maximum does not: a worker's would include the bench process's RSS when it was spawned.)"""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def default_curves() -> tuple[str, ...]:
    """The families timed by default: those the paper reports (``uavrl/data/paper_tables.csv``)."""
    from uavrl.reporting.paper_tables import paper_rows

    return tuple(dict.fromkeys(r.curve for r in paper_rows()))


SPREADS = ("jitter", "box")
"""How the bench draws designs: ``jitter`` around the default (:data:`JITTER`), ``box`` uniformly
over each searched parameter's whole search box."""


def _designs(curve: str, batch: int, spread: str = "jitter") -> torch.Tensor:
    """``batch`` distinct designs of family ``curve`` (see :data:`SPREADS`: around its default design
    within :data:`JITTER`, or uniform over the search box), fixed by a seed: the family, its
    parameters, box and searched set all come from its config."""
    from uavrl.configuration.config import compose
    from uavrl.configuration.experiment import build_curve, search_index
    from uavrl.physics import Scenario

    cfg = compose("evaluate", [f"curve={curve}"]).curve
    family, design, box = build_curve(Scenario(), cfg)
    g = torch.Generator().manual_seed(0)
    params = design.expand(batch, -1).clone()
    for j in search_index(family, cfg.get("search")):
        lo, hi = float(box[0, j]), float(box[1, j])
        u = torch.rand(batch, generator=g, dtype=torch.float64)
        if spread == "box":
            params[:, j] = lo + u * (hi - lo)
        else:
            params[:, j] += (u * 2 - 1) * JITTER * (hi - lo)
            params[:, j] = params[:, j].clamp(lo, hi)
    return family.project(params)


def _fix_threads() -> None:
    """Switch this process to the fixed thread policy (``POLICIES``): torch keeps its own thread
    count in the hot path, the kernel runs on every allowed core, the power before the coverage."""
    from uavrl.physics import threads

    threads.torch_threads_for = lambda elements, current: current
    threads.kernel_threads = lambda work, requested, default: max(1, int(requested or default))
    threads.power_beside_coverage = lambda work, power_samples, requested, default: False  # power, then coverage
    from uavrl.physics import coverage, native

    coverage.torch_threads_for = threads.torch_threads_for
    native.kernel_threads = threads.kernel_threads


def worker(
    curve: str,
    grid_n: int,
    dt: float,
    batch: int,
    backend: str,
    min_time: float,
    policy: str = "measured",
    channels: str = "own",
    spread: str = "jitter",
) -> dict:
    """Time one setting in this process and return its rate and memory (``backend`` ``reference``:
    the NumPy brute force; ``policy``: see :data:`POLICIES`; ``channels``: ``own`` (the paper's
    orthogonal channels), ``shared`` (every UAV on one channel: the SINR rule) or ``proximity``
    (:data:`PROXIMITY_CHANNELS` given out by proximity at every sample); ``spread``: the designs,
    :data:`SPREADS`)."""
    if policy == "fixed":
        _fix_threads()
    from uavrl.physics import (
        CoverageSpec,
        EnergySpec,
        Scenario,
        evaluate_designs,
        make_curve,
        native,
    )
    from uavrl.physics.coverage import sample_times, user_grid

    scenarios = {
        "own": {},
        "shared": {"channels": (0,) * Scenario().N},
        "proximity": {"channels": PROXIMITY_CHANNELS, "assignment": "proximity"},
    }
    c = make_curve(curve, Scenario(**scenarios[channels]))
    reference = backend == "reference"
    spec = CoverageSpec(grid_n=grid_n, dt=dt, backend="auto" if reference else backend)
    params = _designs(curve, batch, spread)
    base_rss = _rss_mb()
    if reference:
        from uavrl.physics import reference as ref  # the brute force the test suite checks the kernels against

        pts, _ = user_grid(c.scenario.rho, grid_n)
        t, wrap = sample_times(c, spec)

        def once() -> None:
            xy = c.positions(params, t).numpy()
            for b in range(batch):
                ref.outage_maps_numpy(xy[b], pts.numpy(), c.scenario.coverage_radius_sq, dt, wrap)
    else:

        def once() -> None:
            evaluate_designs(c, params, EnergySpec(), spec)

    once()  # warm-up
    got = timed(once, batch, min_time)
    return {
        **got,
        "peak_rss_mb": _rss_mb(),
        "rss_before_mb": base_rss,
        "kernel_threads": native.LAST_WORK.get("threads") if backend == "native" else None,
    }


def timed(once: Callable[[], object], evals: int, min_time: float) -> dict:
    """Call ``once`` (``evals`` evaluations a call) for a window of at least ``min_time`` s: its rate,
    calls, seconds and median call (ms)."""
    calls, t0 = [], time.perf_counter()
    while True:  # the whole window, however many calls: on a shared machine a short one is mostly noise
        t1 = time.perf_counter()
        once()
        calls.append(time.perf_counter() - t1)
        elapsed = time.perf_counter() - t0
        if elapsed >= min_time:
            break
    reps = len(calls)
    return {
        "evals_per_s": evals * reps / elapsed,
        "reps": reps,
        "seconds": elapsed,
        "median_call_ms": 1e3 * sorted(calls)[reps // 2],
    }


CLI_ROUNDS = 3
"""Windows of each side of a command-line row (the command, then evaluate_designs, in turn, each a
third of ``--min-time``): each side reports its median window."""


def cli_worker(curve: str, grid_n: int, dt: float, batch: int, min_time: float) -> dict:
    """The command line over a file of :data:`CLI_DESIGNS` box designs (``python -m uavrl.evaluate
    designs=FILE``, maps and rows written, ``max_plots=0``; its own figure, ``N design(s) in X s``:
    the batches, maps, rows and grid file, not the interpreter's start-up) against
    ``evaluate_designs`` over the same designs at the same batch in this process,
    :data:`CLI_ROUNDS` windows of each in turn."""
    import re
    import tempfile

    from uavrl.physics import CoverageSpec, EnergySpec, Scenario, evaluate_designs, make_curve

    c = make_curve(curve, Scenario())
    params = _designs(curve, CLI_DESIGNS, "box")
    spec = CoverageSpec(grid_n=grid_n, dt=dt)
    with tempfile.TemporaryDirectory(prefix="uavrl-bench-cli-") as tmp:
        csv = Path(tmp) / "designs.csv"
        rows = [",".join(c.param_names)] + [",".join(repr(float(v)) for v in r) for r in params.tolist()]
        csv.write_text("\n".join(rows) + "\n")
        runs = iter(range(10**9))

        def command() -> float:
            """One run of the command; the seconds it reports."""
            run = Path(tmp) / f"run{next(runs)}"
            p = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "uavrl.evaluate",
                    f"curve={curve}",
                    f"designs={csv}",
                    f"coverage.grid_n={grid_n}",
                    f"coverage.dt={dt:g}",
                    f"batch={batch}",
                    "max_plots=0",
                    f"hydra.run.dir={run}",
                ],
                capture_output=True,
                text=True,
                cwd=REPO,
            )
            took = re.search(r"(\d+) design\(s\) in ([0-9.]+) s", p.stderr)
            if p.returncode != 0 or took is None:
                raise RuntimeError(p.stderr.strip().splitlines()[-1] if p.stderr.strip() else "uavrl.evaluate failed")
            shutil.rmtree(run)
            return float(took.group(2))

        def command_window(seconds: float) -> dict:
            spent, reps = 0.0, 0
            while spent < seconds or reps == 0:
                spent += command()
                reps += 1
            return {"evals_per_s": len(params) * reps / spent, "reps": reps, "seconds": spent}

        def library() -> None:
            for i in range(0, len(params), batch):
                evaluate_designs(c, params[i : i + batch], EnergySpec(), spec)

        library()  # warm-up: the kernel
        sides: dict[str, list[dict]] = {"cli": [], "evaluate_designs": []}
        for _ in range(CLI_ROUNDS):  # the setting's time split between the rounds of both sides
            sides["cli"].append(command_window(min_time / CLI_ROUNDS))
            sides["evaluate_designs"].append(timed(library, len(params), min_time / CLI_ROUNDS))
    cli, lib = median_window(sides["cli"]), median_window(sides["evaluate_designs"])
    return {
        "evals_per_s": cli["evals_per_s"],
        "evaluate_designs_evals_per_s": lib["evals_per_s"],
        "cli_over_evaluate_designs": cli["evals_per_s"] / lib["evals_per_s"],
        "designs": len(params),
        "windows_evals_per_s": [w["evals_per_s"] for w in sides["cli"]],
        "evaluate_designs_windows_evals_per_s": [w["evals_per_s"] for w in sides["evaluate_designs"]],
        "peak_rss_mb": _rss_mb(),
    }


_SPIN = """
import os, sys, time
parent, end = os.getppid(), time.monotonic() + float(sys.argv[1])
while time.monotonic() < end and os.getppid() == parent:
    for _ in range(200000):
        pass
"""


@contextmanager
def neighbour(busy: bool) -> Iterator[None]:
    """A CPU-bound neighbour process (one core's worth of pure-Python spinning) while the block runs
    (``busy``), ended afterwards; it also ends by itself when the bench is gone or after
    :data:`NEIGHBOUR_LIFETIME_S`, so an interrupted bench leaves no spinning process behind."""
    if not busy:
        yield
        return
    p = subprocess.Popen(
        [sys.executable, "-c", _SPIN, str(NEIGHBOUR_LIFETIME_S)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(0.3)  # running before the timed process takes its first CPU reading
        yield
    finally:
        p.kill()
        p.wait()


def check_floors(rows: list[dict]) -> list[dict]:
    """Each floor of :data:`FLOORS` against the rows measured (native backend, measured policy):
    ``{curve, grid_n, dt_s, batch, condition, floor_evals_per_s, evals_per_s, met}``; floors of
    settings not run are left out."""
    out = []
    for n, dt, b, cond, floor in FLOORS:
        for r in rows:
            if (r["grid_n"], r["dt_s"], r["batch"], r["backend"]) == (n, dt, b, "native"):
                got = r["evals_per_s"] if cond == "quiet" else r["busy_evals_per_s"]
                out.append(
                    {
                        "curve": r["curve"],
                        "grid_n": n,
                        "dt_s": dt,
                        "batch": b,
                        "condition": cond,
                        "floor_evals_per_s": floor,
                        "evals_per_s": got,
                        "met": got >= floor,
                    }
                )
    return out


class _OneLineParser(argparse.ArgumentParser):
    """argparse that reports a bad command line on one line (no usage block) and exits 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"uavrl.bench: error: {message} (see python -m uavrl.bench --help)\n")


def main(argv: list[str] | None = None) -> int:
    ap = _OneLineParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=None, help="run folder (default runs/bench/<time>); must be new or empty")
    ap.add_argument(
        "--min-time",
        type=float,
        default=3.0,
        help=f"seconds to time each setting (default 3, at most {MAX_MIN_TIME:g})",
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="batch-1 settings (and the first family's box and command-line rows at their first setting), 1 s of timing only",
    )
    ap.add_argument(
        "--backends", default="native,torch", help="comma-separated coverage backends to time (default native,torch)"
    )
    ap.add_argument("--updates", default="eager,compiled", help="update-step variants to time: eager,compiled or none")
    ap.add_argument(
        "--curves",
        default=None,
        help="comma-separated families to time (default: those the paper reports, "
        f"{','.join(default_curves())}; any registered family, plugins included)",
    )
    ap.add_argument(
        "--neighbour",
        choices=("both", "quiet"),
        default="both",
        help="both: time every setting quiet and beside a busy neighbour (default); quiet: quiet only",
    )
    ap.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)  # 7 items, an 8th: the designs' spread
    ap.add_argument("--cli-worker", nargs=4, help=argparse.SUPPRESS)
    ap.add_argument("--update-worker", choices=("eager", "compiled"), help=argparse.SUPPRESS)
    case = next((x for x in (sys.argv[1:] if argv is None else argv) if x.startswith("case=")), None)
    try:
        if case is not None:  # (argparse's line would call it an unrecognized argument)
            from uavrl.configuration.config import no_case_line

            ap.error(no_case_line("bench", case))
        a = ap.parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)
    if a.worker:
        if len(a.worker) not in (7, 8):
            ap.error("--worker takes curve grid_n dt batch backend policy channels [spread]")
        curve, n, dt, b, backend, policy, channels, spread = (*a.worker, "jitter")[:8]
        interrupt.pause_point("worker")
        print(json.dumps(worker(curve, int(n), float(dt), int(b), backend, a.min_time, policy, channels, spread)))
        return 0
    if a.cli_worker:
        curve, n, dt, b = a.cli_worker
        print(json.dumps(cli_worker(curve, int(n), float(dt), int(b), a.min_time)))
        return 0
    if a.update_worker:
        print(json.dumps(update_worker(a.update_worker == "compiled", a.min_time)))
        return 0
    from uavrl.shell.app import run_study

    return run_study(
        "uavrl.bench",
        lambda: _bench(a, argv),
        "the unfinished run folder was removed (a benchmark restarts from its beginning)",
    )


MAX_MIN_TIME = 3600.0
"""The longest ``--min-time`` (s): an hour's window per setting already averages out a shared machine,
and the bench times dozens of settings."""


def flag_items(flag: str, text: str) -> list[str]:
    """The items of a comma-separated flag: none empty, each once (ConfigError naming ``flag``)."""
    items = [x.strip() for x in text.split(",")]
    if "" in items:
        raise ConfigError(f"{flag}={text!r} has an empty item: allowed a comma-separated list, each item named")
    twice = next((x for x in items if items.count(x) > 1), None)
    if twice is not None:
        raise ConfigError(f"{flag}={text!r} lists {twice!r} twice: list each once")
    return items


def _bench(a: argparse.Namespace, argv: list[str] | None) -> int:
    try:
        backends = flag_items("--backends", a.backends)
        updates = [x for x in flag_items("--updates", a.updates) if x != "none"]
        for x in backends:
            if x not in ("native", "torch"):
                raise ConfigError(f"--backends: {x!r} is not a known backend: allowed native, torch")
        for x in updates:
            if x not in ("eager", "compiled"):
                raise ConfigError(f"--updates: {x!r} is not a known variant: allowed eager, compiled, none")
        if not 0 < a.min_time <= MAX_MIN_TIME:
            raise ConfigError(f"--min-time={a.min_time:g} is out of range: allowed > 0 and <= {MAX_MIN_TIME:g} (s)")
        from uavrl.physics import CURVES
        from uavrl.core.plugins import load_plugins

        load_plugins()
        a.curves = flag_items("--curves", ",".join(default_curves()) if a.curves is None else a.curves)
        for x in a.curves:
            check_choice("--curves", x, CURVES)
        default = a.out is None
        out = Path(a.out or f"runs/bench/{time.strftime('%Y-%m-%d_%H-%M-%S')}")
        folder = RunFolder.create(
            out,
            key="--out",
            config_yaml=json.dumps(vars(a), indent=2) + "\n",
            info={"entry": "bench", "argv": list(sys.argv[1:] if argv is None else argv)},
            unique=default,
            resumable=False,
        )
    except ConfigError as e:
        print(f"uavrl.bench: error: {e}", file=sys.stderr)
        return 2
    try:
        return _measure(a, folder, backends, updates)
    except BaseException:
        shutil.rmtree(folder.path, ignore_errors=True)
        raise


def _measure(a: argparse.Namespace, folder: RunFolder, backends: list[str], updates: list[str]) -> int:
    settings = [s for s in SETTINGS if s[2] == 1] if a.quick else SETTINGS
    min_time = "1" if a.quick else str(a.min_time)
    rows = []
    from uavrl.core.progress import progress_bar

    jobs = [(c, *s, x) for c in a.curves for s in settings for x in backends]
    refs: dict[tuple, float] = {}
    conditions = ("quiet", "busy") if a.neighbour == "both" else ("quiet",)
    for curve, n, dt, b, backend in progress_bar(jobs, desc="bench"):
        row = {"curve": curve, "grid_n": n, "dt_s": dt, "batch": b, "backend": backend}
        rounds = FLOOR_ROUNDS if any((n, dt, b) == f[:3] for f in FLOORS) and backend == "native" else 1
        windows: dict[str, list[dict]] = {}
        for _ in range(rounds):  # the variants in turn, so that each sees the machine's same minutes
            for policy in POLICIES:
                for cond in conditions:
                    with neighbour(cond == "busy"):
                        got = _spawn_setting(curve, n, dt, b, backend, min_time, policy)
                    prefix = ("" if policy == "measured" else "fixed_policy_") + ("busy_" if cond == "busy" else "")
                    windows.setdefault(prefix, []).append(got)
        for prefix, got in windows.items():
            pick = median_window(got)
            if prefix == "":
                row.update(pick)  # the row's own figures: the measured policy, quiet
            row[prefix + "evals_per_s"] = pick["evals_per_s"]
            row[prefix + "kernel_threads"] = pick["kernel_threads"]
            if rounds > 1:
                row[prefix + "windows_evals_per_s"] = [g["evals_per_s"] for g in got]
        if (curve, n, dt) not in refs:  # the reference rate is per design: one run per (curve, grid, dt)
            refs[curve, n, dt] = _spawn_setting(curve, n, dt, 1, "reference", "1")["evals_per_s"]
        ref = refs[curve, n, dt]
        rows.append({**row, "reference_evals_per_s": ref, "speedup_vs_reference": row["evals_per_s"] / ref})
    limits = machine_limits()
    work = {
        f"{c}_{n}_{dt:g}": work_per_eval(c, n, dt)
        for c in a.curves
        for n, dt in sorted({(s[0], s[1]) for s in settings})
    }
    for row in rows:
        w = work[f"{row['curve']}_{row['grid_n']}_{row['dt_s']:g}"]
        row["tests_per_eval"] = w[f"{row['backend']}_tests"]
        row["ns_per_test"] = 1e9 / (row["evals_per_s"] * row["tests_per_eval"])
        row["brute_force_at_peak_evals_per_s"] = min(
            limits["matmul_gflops"] * 1e9 / w["brute_flops"], limits["copy_gbytes_per_s"] * 1e9 / w["brute_bytes"]
        )
    report = {
        "command": "python -m uavrl.bench"
        + (" --quick" if a.quick else "")
        + (f" --backends {a.backends}" if a.backends != "native,torch" else "")
        + (" --neighbour quiet" if a.neighbour == "quiet" else ""),
        "machine_limits": limits,
        "work_per_eval": work,
        "machine": machine(),
        "time": time.strftime("%Y-%m-%d %H:%M:%S"),
        "results": rows,
        "floors": check_floors(rows) if a.neighbour == "both" else [],
    }
    report["sinr"] = sinr_rows(a.curves, backends, a.quick, min_time)
    report["proximity"] = proximity_rows(a.curves, backends, a.quick, min_time)
    report["free_form"] = free_form_rows(backends, a.quick, min_time)
    report["box"] = box_rows(a.curves, backends, a.quick, min_time)
    report["cli"] = cli_rows(a.curves, backends, a.quick, min_time)
    report["envelope"] = envelope_rows(a.curves, a.quick)
    report["update_step"] = [
        {"variant": v, **_spawn_update(v, min_time)} for v in progress_bar(updates, desc="updates")
    ]
    folder.write_json("bench.json", report)
    folder.update_info(status="done")
    print(format_table(rows))
    for f in report["floors"]:
        print(
            f"floor {f['curve']} ({f['grid_n']}, {f['dt_s']:g} s, batch {f['batch']}) {f['condition']}: "
            f"{f['evals_per_s']:.1f} evals/s against >= {f['floor_evals_per_s']:g}: "
            f"{'met' if f['met'] else 'NOT met'}"
        )
    for r in report["sinr"]:
        verdict = (
            "" if r["met"] is None else f" against >= {r['floor_evals_per_s']:g}: {'met' if r['met'] else 'NOT met'}"
        )
        print(
            f"shared channels {r['curve']} ({r['grid_n']}, {r['dt_s']:g} s, batch {r['batch']}) {r['backend']}: "
            f"{r['evals_per_s']:.1f} evals/s{verdict}"
        )
    for r in report["proximity"]:
        print(
            f"channels by proximity {r['curve']} ({r['grid_n']}, {r['dt_s']:g} s, batch {r['batch']}) "
            f"{r['backend']}: {r['evals_per_s']:.1f} evals/s"
        )
    for r in report["free_form"]:
        verdict = (
            "" if r["met"] is None else f" against >= {r['floor_evals_per_s']:g}: {'met' if r['met'] else 'NOT met'}"
        )
        print(
            f"free-form {r['curve']} ({r['grid_n']}, {r['dt_s']:g} s, batch {r['batch']}) {r['backend']}: "
            f"{r['evals_per_s']:.1f} evals/s{verdict}"
        )
    for r in report["box"]:
        print(
            f"box designs {r['curve']} ({r['grid_n']}, {r['dt_s']:g} s, batch {r['batch']}) {r['backend']}: "
            f"{r['evals_per_s']:.1f} evals/s, reference {r['reference_evals_per_s']:.2f} evals/s"
        )
    for r in report["cli"]:
        print(
            f"command line {r['curve']} ({r['grid_n']}, {r['dt_s']:g} s, batch {r['batch']}) over {r['designs']} "
            f"designs: {r['evals_per_s']:.1f} evals/s, evaluate_designs {r['evaluate_designs_evals_per_s']:.1f} "
            f"({r['cli_over_evaluate_designs']:.2f}x), reference {r['reference_evals_per_s']:.2f} evals/s"
        )
    for r in report["envelope"]:
        verdict = "" if r["met"] is None else f" against <= {r['target_ms']:g}: {'met' if r['met'] else 'NOT met'}"
        print(
            f"flight envelope {r['curve']} (box designs, batch {r['batch']}, flight.dt 0.1 s): "
            f"{r['cpu_ms_per_design']:.2f} CPU ms a design{verdict}"
        )
    for u in report["update_step"]:
        print(
            f"update step ({u['variant']}): {u['updates_per_s']:.1f} updates/s (first call {u['first_call_s']:.2f} s)"
        )
    print(f"written: {folder.file('bench.json')}")
    return 0


def machine() -> dict:
    """What ran the bench: cores, versions, the CPU's model and the instruction set of the SINR
    routines' clone it runs (figures of two machines compare only with these)."""
    from uavrl.physics import native

    cpu = native.cpu_info()
    return {
        "cpus": os.cpu_count(),
        "torch_threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "python": platform.python_version(),
        "processor": platform.processor() or platform.machine(),
        "cpu_model": cpu.get("model name", "unknown"),
        "cpu_family_model": f"{cpu.get('cpu family', '?')}/{cpu.get('model', '?')}",
        "kernel_isa": native.best_isa(),
    }


def machine_limits() -> dict:
    """What the cores can do: float32 matrix-product FLOP/s and copy bandwidth, measured here."""
    a = torch.randn(2048, 2048)
    torch.mm(a, a)
    t0 = time.perf_counter()
    for _ in range(5):
        torch.mm(a, a)
    flops = 5 * 2 * 2048**3 / (time.perf_counter() - t0)
    x = torch.empty(64 * 2**20)  # 256 MiB
    y = torch.empty_like(x)
    y.copy_(x)
    t0 = time.perf_counter()
    for _ in range(5):
        y.copy_(x)
    bw = 5 * 2 * x.numel() * 4 / (time.perf_counter() - t0)
    return {"matmul_gflops": flops / 1e9, "copy_gbytes_per_s": bw / 1e9}


def work_per_eval(curve: str, grid_n: int, dt: float) -> dict:
    """Brute-force operation count of one evaluation, and the tests (block bounds + single samples)
    each backend's hierarchy does."""
    from uavrl.physics import CoverageSpec, Scenario, make_curve, native
    from uavrl.physics.coverage import (
        FINEST_BLOCK,
        default_levels,
        sample_times,
        user_grid,
        work_profile,
    )

    c = make_curve(curve, Scenario())
    spec = CoverageSpec(grid_n=grid_n, dt=dt)
    pts, _ = user_grid(c.scenario.rho, grid_n)
    t, _ = sample_times(c, spec)
    xy = c.positions(_designs(curve, 1), t)
    pairs = pts.shape[0] * c.scenario.N * len(t)
    levels = work_profile(xy, pts, c.scenario.coverage_radius_sq, dt)
    native.outage_counts(
        xy, pts, c.scenario.coverage_radius_sq, False, default_levels(dt, len(t), FINEST_BLOCK["native"])
    )
    return {
        "brute_point_uav_samples": pairs,
        # dx, dy, two squares, a sum and a compare per (point, UAV, sample); the (P, T) mask and
        # its run scan read and write about 4 bytes per (point, sample) a pass, ~4 passes
        "brute_flops": 6 * pairs,
        "brute_bytes": 16 * pts.shape[0] * len(t),
        "torch_tests": sum(r["point_uav_tests"] for r in levels),
        "torch_levels": levels,
        "native_tests": sum(native.LAST_WORK[k] for k in ("bound_tests", "tile_tests", "sample_tests")),
        "native_work": dict(native.LAST_WORK),
    }


def update_worker(compiled: bool, min_time: float) -> dict:
    """Time the agents' update step (TD3, Table 1: hidden [256, 256], batch 256) in this process."""
    from uavrl.agents import TD3, TD3Config
    from uavrl.agents.update import CompileSettings, Updater
    from uavrl.configuration.config import compose
    from uavrl.envs import make_env
    from uavrl.solvers.objective import Objective, search_spec
    from uavrl.solvers.training import prepare

    torch.manual_seed(0)
    plan = prepare(compose("train", ["problem=P1", "env.grid_n=11", "env.dt=10"]))
    env = make_env(Objective(plan.phys, plan.problem, search_spec(plan.phys, plan.env)), n_steps=20, batch=16)
    algo = TD3(TD3Config(), env)
    updater = Updater(algo, CompileSettings(enabled=compiled))
    batch = env.rollout(256, break_when_any_done=False).reshape(-1)[:256]
    t0 = time.perf_counter()
    for _ in range(updater.warmup + 2):  # the eager warm-up, then both branches (critic only, critic and actor)
        updater(batch)
    first = time.perf_counter() - t0
    reps, t0 = 0, time.perf_counter()
    while True:
        updater(batch)
        reps += 1
        if time.perf_counter() - t0 >= min_time:
            break
    return {"updates_per_s": reps / (time.perf_counter() - t0), "first_call_s": first, "updates": reps}


def _spawn(args: list[str], what: str) -> dict:
    """Run ``python -m uavrl.bench ARGS`` and return the JSON of its last stdout line; the worker is
    ended (SIGTERM, then SIGKILL) if this process is interrupted while it runs."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "uavrl.bench", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    try:
        out, err = proc.communicate()
    except BaseException:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        raise
    if proc.returncode != 0:
        raise RuntimeError(err.strip().splitlines()[-1] if err.strip() else f"{what} failed")
    return json.loads(out.strip().splitlines()[-1])


def _spawn_update(variant: str, min_time: str) -> dict:
    return _spawn(["--min-time", min_time, "--update-worker", variant], "update worker")


def _spawn_setting(
    curve: str,
    n: int,
    dt: float,
    b: int,
    backend: str,
    min_time: str,
    policy: str = "measured",
    channels: str = "own",
    spread: str = "jitter",
) -> dict:
    """Run one setting in a fresh process (so its peak RSS is its own) and return its figures."""
    return _spawn(
        [
            "--min-time",
            min_time,
            "--worker",
            curve,
            str(n),
            str(dt),
            str(b),
            backend,
            policy,
            channels,
            *([spread] if spread != "jitter" else []),
        ],
        "bench worker",
    )


_BOX_REFERENCE: dict[tuple, float] = {}
"""The reference's evaluations/s on box designs per (curve, grid_n, dt_s), timed once a run."""


def box_reference(curve: str, n: int, dt: float) -> float:
    """The NumPy reference's rate on the box designs at (``n``, ``dt``), timed once per bench run
    (the box rows and the command line's rows read the same designs)."""
    if (curve, n, dt) not in _BOX_REFERENCE:
        _BOX_REFERENCE[curve, n, dt] = _spawn_setting(curve, n, dt, 1, "reference", "1", spread="box")["evals_per_s"]
    return _BOX_REFERENCE[curve, n, dt]


def box_rows(curves: list[str], backends: list[str], quick: bool, min_time: str) -> list[dict]:
    """Evaluations/s of designs uniform over each family's search box (:data:`BOX_SETTINGS`), quiet,
    native, each in its own process, with the NumPy reference on the same designs."""
    from uavrl.core.progress import progress_bar

    jobs = [(c, *s) for c in curves[: 1 if quick else None] for s in BOX_SETTINGS if "native" in backends]
    rows = []
    for curve, n, dt, b in progress_bar(jobs, desc="bench (box designs)"):
        got = _spawn_setting(curve, n, dt, b, "native", min_time, spread="box")
        ref = box_reference(curve, n, dt)
        rows.append(
            {
                "curve": curve,
                "grid_n": n,
                "dt_s": dt,
                "batch": b,
                "backend": "native",
                "designs": "box",
                "evals_per_s": got["evals_per_s"],
                "peak_rss_mb": got["peak_rss_mb"],
                "kernel_threads": got["kernel_threads"],
                "reference_evals_per_s": ref,
                "speedup_vs_reference": got["evals_per_s"] / ref,
            }
        )
    return rows


def cli_rows(curves: list[str], backends: list[str], quick: bool, min_time: str) -> list[dict]:
    """The command line over a designs file against evaluate_designs (:data:`CLI_SETTINGS`, quiet,
    native), each setting in its own process, with the NumPy reference's rate on the same designs."""
    from uavrl.core.progress import progress_bar

    settings = CLI_SETTINGS[:1] if quick else CLI_SETTINGS
    jobs = [(c, *s) for c in curves[: 1 if quick else None] for s in settings if "native" in backends]
    rows = []
    for curve, n, dt, b in progress_bar(jobs, desc="bench (command line)"):
        got = _spawn(["--min-time", min_time, "--cli-worker", curve, str(n), str(dt), str(b)], "bench CLI worker")
        ref = box_reference(curve, n, dt)
        rows.append(
            {
                "curve": curve,
                "grid_n": n,
                "dt_s": dt,
                "batch": b,
                "backend": "native",
                **got,
                "reference_evals_per_s": ref,
                "speedup_vs_reference": got["evals_per_s"] / ref,
            }
        )
    return rows


def envelope_rows(curves: list[str], quick: bool) -> list[dict]:
    """CPU time of the flight envelope per design (:data:`ENVELOPE_BATCH` designs uniform over each family's
    box, ``flight.dt`` = 0.1 s, one torch thread, the median of :data:`ENVELOPE_ROUNDS` rounds; in this
    process) against :data:`ENVELOPE_TARGETS_MS`; the first family only with ``quick``."""
    from uavrl.physics import Scenario, make_curve
    from uavrl.physics.flight import flight_envelope
    from uavrl.core.progress import progress_bar

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    rows = []
    try:
        families = list(dict.fromkeys([*curves, *(ENVELOPE_TARGETS_MS if not quick else ())]))[: 1 if quick else None]
        for curve in progress_bar(families, desc="bench (flight envelope)"):
            family = make_curve(curve, Scenario())
            params = _designs(curve, ENVELOPE_BATCH, "box")
            flight_envelope(family, params[:8])  # (first-call costs apart)
            rounds = []
            for _ in range(ENVELOPE_ROUNDS):
                t0 = time.process_time()
                flight_envelope(family, params)
                rounds.append(1e3 * (time.process_time() - t0) / ENVELOPE_BATCH)
            ms = sorted(rounds)[len(rounds) // 2]
            target = ENVELOPE_TARGETS_MS.get(curve)
            rows.append(
                {
                    "curve": curve,
                    "batch": ENVELOPE_BATCH,
                    "flight_dt_s": 0.1,
                    "designs": "box",
                    "cpu_ms_per_design": ms,
                    "rounds_cpu_ms_per_design": rounds,
                    "target_ms": target,
                    "met": None if target is None else ms <= target,
                }
            )
    finally:
        torch.set_num_threads(threads)
    return rows


def sinr_rows(curves: list[str], backends: list[str], quick: bool, min_time: str) -> list[dict]:
    """Evaluations/s with every UAV on one channel (:data:`SINR_SETTINGS`), quiet, each in its own
    process, with the floor of :data:`SINR_FLOORS` beside the native rows."""
    jobs = [
        (c, n, dt, b, x)
        for c in curves
        for n, dt, b, xs in (SINR_SETTINGS[:1] if quick else SINR_SETTINGS)
        for x in xs
        if x in backends
    ]
    return quiet_rows(jobs, SINR_FLOORS, min_time, "shared", "bench (shared channels)")


def proximity_rows(curves: list[str], backends: list[str], quick: bool, min_time: str) -> list[dict]:
    """Evaluations/s with channels by proximity (:data:`PROXIMITY_SETTINGS`), quiet, native only."""
    jobs = [
        (c, n, dt, b, "native")
        for c in curves
        for n, dt, b in (PROXIMITY_SETTINGS[:1] if quick else PROXIMITY_SETTINGS)
        if "native" in backends
    ]
    return quiet_rows(jobs, {}, min_time, "proximity", "bench (channels by proximity)")


def free_form_rows(backends: list[str], quick: bool, min_time: str) -> list[dict]:
    """Evaluations/s of the free-form family (:data:`FREE_FORM_SETTINGS`, D = 71), quiet, each in its
    own process, against :data:`FREE_FORM_FLOORS` (native)."""
    jobs = [
        (c, n, dt, b, x)
        for c, n, dt, b in (FREE_FORM_SETTINGS[:1] if quick else FREE_FORM_SETTINGS)
        for x in ("native",)
        if x in backends
    ]
    return quiet_rows(jobs, FREE_FORM_FLOORS, min_time, "own", "bench (free-form family)")


def quiet_rows(jobs: list[tuple], floors: dict[tuple, float], min_time: str, channels: str, desc: str) -> list[dict]:
    """Each (curve, grid_n, dt, batch, backend) of ``jobs`` timed quiet in its own process, with the
    floor of ``floors[(grid_n, dt, batch)]`` beside the native rows."""
    from uavrl.core.progress import progress_bar

    rows = []
    for curve, n, dt, b, backend in progress_bar(jobs, desc=desc):
        got = _spawn_setting(curve, n, dt, b, backend, min_time, channels=channels)
        floor = floors.get((n, dt, b)) if backend == "native" else None
        rows.append(
            {
                "curve": curve,
                "grid_n": n,
                "dt_s": dt,
                "batch": b,
                "backend": backend,
                "channels": channels,
                "evals_per_s": got["evals_per_s"],
                "peak_rss_mb": got["peak_rss_mb"],
                "kernel_threads": got["kernel_threads"],
                "floor_evals_per_s": floor,
                "met": None if floor is None else got["evals_per_s"] >= floor,
            }
        )
    return rows


def format_table(rows: list[dict]) -> str:
    """Markdown table of the results: evals/s quiet and beside a busy neighbour under the measured
    thread policy, the same under the fixed one, then the reference and the work."""

    def rate(r: dict, key: str) -> str:
        v = r.get(key)
        return "–" if v is None else f"{v:.1f}"

    head = (
        "| curve | grid | dt (s) | batch | backend | evals/s | beside a neighbour | fixed threads: quiet "
        "| fixed threads: beside a neighbour | reference evals/s | speed-up | peak RSS (MB) "
        "| tests per eval | ns per test | brute force at machine peak (evals/s) |"
    )
    lines = [head, "|" + "---|" * 15]
    for r in rows:
        lines.append(
            f"| {r['curve']} | {r['grid_n']} | {r['dt_s']:g} | {r['batch']} | {r['backend']} | {r['evals_per_s']:.1f} | "
            f"{rate(r, 'busy_evals_per_s')} | {rate(r, 'fixed_policy_evals_per_s')} | "
            f"{rate(r, 'fixed_policy_busy_evals_per_s')} | "
            f"{r['reference_evals_per_s']:.2f} | {r['speedup_vs_reference']:.0f}x | {r['peak_rss_mb']:.0f} | "
            f"{r['tests_per_eval']:.2e} | {r['ns_per_test']:.1f} | {r['brute_force_at_peak_evals_per_s']:.0f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":  # run the importable module (its worker processes import it too)
    from uavrl.bench import main as _main

    sys.exit(_main())
