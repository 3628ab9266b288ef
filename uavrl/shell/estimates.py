"""Time estimates from this machine's measured rates, and the whole job's progress line.

:mod:`uavrl.shell.resources` refuses work on a *lower bound* (coverage pairs at an optimistic rate), so
that a refusal is certain. A user planning a comparison, a reproduction or a plan wants the other
number: about how long it will take here. This module gives it, from rates measured on this
machine (once a week, a few seconds, cached beside the lower bound's calibration in
``$XDG_CACHE_HOME/uavrl/calibration.json``):

* **evaluations**: seconds per evaluation of the default spiral through
  :func:`uavrl.physics.evaluate_designs` at three resolutions (:data:`PROBES`), interpolated in
  log-log over the coverage pairs (points x UAVs x samples) of the resolution asked for, times the
  measured cost ratio of shared channels (SINR) where the scenario reuses a channel;
* **gradient updates**: seconds per TD3 update at the agent's sizes (measured per size, a few ms);
* **figures**: seconds to draw and write one PNG (a maps and a paths figure of :mod:`uavrl.reporting.plots`);
* **libraries** a job imports only when it runs (cma, optuna, pymoo, TorchRL's training parts,
  pyplot): seconds to import each, measured in a child process (:func:`import_seconds`);
* **jobs**: what a study pays per job beyond its evaluations, measured while it is validated
  (each job composes and checks its config again when it runs), and for a phase run as its own
  process the wall time of a child Python importing torch, Hydra and the physics.

The estimate is printed before a comparison, reproduction, plan, sweep or large evaluation, beside
the lower bound; :func:`job_starting` prints "job k of n" with the time left for the whole study.
``$UAVRL_RATES`` (JSON of the fields of :class:`Rates` and :class:`ProcessRates`) sets the rates
instead of measuring them. The evaluation rates take about a second to measure; the process and
figure rates, a few seconds in child processes, are measured only for a study's estimate.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING, TextIO

from uavrl.core.errors import ConfigError

if TYPE_CHECKING:  # (no torch at import: refusals stay cheap)
    from uavrl.shell.resources import JobRecord, Resolution

RATES_ENV = "UAVRL_RATES"
"""Environment variable holding :class:`Rates` as JSON (tests, or a machine measured elsewhere)."""
PROBES = ((9, 100.0), (41, 0.5), (101, 0.1))
"""(grid_n, coverage dt in s) of the timed evaluations, over the 1000 s horizon of Table 1."""
PROBE_BATCH = 4
"""Designs per timed call (the solvers evaluate in batches; per-call costs are shared)."""
PROXIMITY_SCORES_PER_S = 1.5e9
"""(partition, UAV pair, sample) scores per second of the channel assignment by proximity, as measured
on 2 cores (:data:`uavrl.shell.resources.PARTITION_OPS_PER_S` is six times it, an optimistic bound)."""


@dataclass(frozen=True)
class Rates:
    """This machine's measured rates (s)."""

    pairs: tuple[float, ...]
    """Coverage pairs (points x UAVs x samples) of each probe of :data:`PROBES`."""
    seconds: tuple[float, ...]
    """Seconds per evaluation at each probe (own channels)."""
    shared_factor: float
    """Cost of an evaluation with every UAV on one channel over its cost on own channels (at the middle probe)."""

    def evaluation_s(self, pairs: float, shared: bool = False) -> float:
        """Seconds per evaluation of ``pairs`` coverage pairs: log-log interpolation between the probes,
        the coarsest probe's time below it, proportional to the pairs beyond the finest."""
        xs, ys = self.pairs, self.seconds
        if pairs <= xs[0]:
            t = ys[0]
        elif pairs >= xs[-1]:
            t = ys[-1] * pairs / xs[-1]
        else:
            i = next(i for i in range(1, len(xs)) if pairs <= xs[i])
            w = math.log(pairs / xs[i - 1]) / math.log(xs[i] / xs[i - 1])
            t = math.exp((1 - w) * math.log(ys[i - 1]) + w * math.log(ys[i]))
        return t * (self.shared_factor if shared else 1.0)


def _probe_pairs(grid_n: int, dt: float, uavs: int = 5, horizon: float = 1000.0) -> float:
    from uavrl.shell.resources import grid_points

    return float(grid_points(grid_n)) * uavs * math.ceil(horizon / dt - 1e-9)


def measure_rates() -> Rates:
    """Time the probes (about a second): the default spiral, :data:`PROBE_BATCH` designs per call,
    the faster of two calls after a warm-up."""
    import dataclasses

    import torch

    from uavrl.physics import Scenario, evaluate_designs
    from uavrl.physics.coverage import CoverageSpec
    from uavrl.physics.curves import make_curve
    from uavrl.physics.evaluator import EnergySpec

    def per_eval(scenario: Scenario, grid_n: int, dt: float) -> float:
        curve = make_curve("spiral", scenario)
        params = torch.tensor([[0.77, 13.4163]], dtype=torch.float64).repeat(PROBE_BATCH, 1)
        params[:, 0] += torch.linspace(-0.05, 0.05, PROBE_BATCH, dtype=torch.float64)
        spec = CoverageSpec(grid_n=grid_n, dt=dt)
        best = math.inf
        for _ in range(2):
            t0 = time.perf_counter()
            evaluate_designs(curve, params, EnergySpec(), spec, "cpu")
            best = min(best, time.perf_counter() - t0)
        return best / PROBE_BATCH

    own = Scenario()
    per_eval(own, *PROBES[0])  # warm-up: first-call costs are not per evaluation
    seconds = tuple(per_eval(own, n, dt) for n, dt in PROBES)
    shared = dataclasses.replace(own, channels=(0,) * own.N)
    factor = max(1.0, per_eval(shared, *PROBES[1]) / seconds[1])
    return Rates(tuple(_probe_pairs(n, dt) for n, dt in PROBES), seconds, factor)


@dataclass(frozen=True)
class ProcessRates:
    """What processes and figures cost on this machine (s): measured in child processes (a few
    seconds), only for the estimate of a study (a sweep, a comparison, a reproduction, a plan)."""

    figure_s: float
    """Seconds to draw and write one PNG figure (the mean of a maps and a paths figure of :mod:`uavrl.reporting.plots`)."""
    first_figures_s: float
    """Extra seconds of a process's first figures (matplotlib's warm-up), paid once per process that draws."""
    startup_s: float
    """Seconds a phase run as its own process takes to start and end around its work: Python with torch,
    Hydra and uavrl's physics imported (timed as a whole child process)."""


def measure_process_rates() -> ProcessRates:
    return ProcessRates(*_figure_seconds(), _child_seconds(STARTUP_IMPORTS))


def _child_seconds(code: str) -> float:
    """Wall seconds of a fresh Python running ``code``, start to exit."""
    import subprocess

    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=300, check=True)
    return time.perf_counter() - t0


FIGURE_PROBE = """
import json, math, sys, tempfile, time
from pathlib import Path
import numpy as np
from uavrl.physics import Scenario
from uavrl.physics.curves import make_curve
from uavrl.reporting.plots import MapFacts, plot_maps, plot_paths
curve = make_curve("spiral", Scenario())
params = np.array([0.77, 13.4163, 1000.0])
maps = np.where(np.hypot(*np.meshgrid(np.linspace(-1, 1, 41), np.linspace(-1, 1, 41))) <= 1, 1.0, np.nan)
rounds = []
with tempfile.TemporaryDirectory() as d:
    for _ in range(3):
        t0 = time.perf_counter()
        plot_maps(Path(d) / "maps.png", curve, params, maps, 10 * maps, MapFacts(1000.0, 0.9, 1.0, 100.0, 10.0, False))
        plot_paths(Path(d) / "paths.png", curve, params)
        rounds.append((time.perf_counter() - t0) / 2)
print(json.dumps(rounds))
"""
"""Draws a maps and a paths figure of the default spiral three times in a fresh process: seconds per
figure of each round (the first pays matplotlib's warm-up: fonts, layout caches)."""


def _figure_seconds() -> tuple[float, float]:
    """(seconds per figure once warm, extra seconds of a process's first round of figures)."""
    import subprocess

    out = subprocess.run([sys.executable, "-c", FIGURE_PROBE], capture_output=True, text=True, timeout=300, check=True)
    rounds = json.loads(out.stdout.strip().splitlines()[-1])
    steady = min(rounds[1:])
    return steady, max(0.0, 2 * (rounds[0] - steady))


RATES_MAX_AGE_S = 7 * 86400.0
"""A cached measurement older than this (s) is measured again (a machine's load and software change)."""


_MEASURED: dict[str, object] = {}
"""This process's measurements (or reads of the cache), by kind."""


def _env_rates() -> dict | None:
    raw = os.environ.get(RATES_ENV)
    if not raw:
        return None
    try:
        given = json.loads(raw)
        if not isinstance(given, dict):
            raise TypeError("not a JSON object")
        return given
    except (ValueError, TypeError) as e:
        raise ConfigError(f"{RATES_ENV}: allowed a JSON object ({e})") from None


def _cached(kind: str, build: type, measure: Callable[[], object], check: Callable[[object], bool]) -> object:
    """A measurement of ``kind``: from ``$UAVRL_RATES``, this process, the cache (younger than
    :data:`RATES_MAX_AGE_S`), else measured now and cached (per machine, torch and uavrl version,
    as :func:`uavrl.shell.resources.evaluation_overhead_s`)."""
    given = _env_rates()
    names = [f.name for f in fields(build)]
    if given is not None:
        try:
            got = build(
                **{n: tuple(map(float, given[n])) if isinstance(given[n], list) else float(given[n]) for n in names}
            )
        except (KeyError, TypeError, ValueError) as e:
            raise ConfigError(f"{RATES_ENV}: allowed JSON with {', '.join(names)} ({type(e).__name__}: {e})") from None
        if not check(got):
            raise ConfigError(
                f"{RATES_ENV}: {kind}: allowed as many positive pairs as seconds (at least 2), positive "
                "factors and seconds >= 0"
            )
        return got
    if kind in _MEASURED:
        return _MEASURED[kind]
    from uavrl.shell.resources import atomic_cache_write, calibration_file, calibration_key

    path, key = calibration_file(), f"{kind}|" + calibration_key()
    try:
        raw = json.loads(path.read_text())[key]
        if 0 <= time.time() - float(raw["measured_at"]) <= RATES_MAX_AGE_S:
            _MEASURED[kind] = build(**{n: tuple(raw[n]) if isinstance(raw[n], list) else float(raw[n]) for n in names})
            return _MEASURED[kind]
    except (OSError, ValueError, KeyError, TypeError):
        pass
    _MEASURED[kind] = measure()
    atomic_cache_write(path, key, {**asdict(_MEASURED[kind]), "measured_at": time.time()})
    return _MEASURED[kind]


def _good_rates(r: Rates) -> bool:
    return (
        len(r.pairs) == len(r.seconds) >= 2
        and r.shared_factor > 0
        and all(math.isfinite(v) and v > 0 for v in (*r.pairs, *r.seconds))
    )


def rates() -> Rates:
    """This machine's evaluation rates (about a second to measure, then cached)."""
    return _cached("rates", Rates, measure_rates, _good_rates)  # type: ignore[return-value]


def process_rates() -> ProcessRates:
    """What processes and figures cost here (a few seconds to measure in child processes, then cached)."""
    return _cached(
        "process",
        ProcessRates,
        measure_process_rates,  # type: ignore[return-value]
        lambda p: all(math.isfinite(v) and v >= 0 for v in asdict(p).values()),
    )


_UPDATES: dict[tuple[int, tuple[int, ...], int], float] = {}


def update_seconds(dim: int, hidden: tuple[int, ...], batch: int) -> float:
    """Seconds per TD3 gradient update (two critics, one actor, Adam) with ``dim`` parameters,
    ``hidden`` layers and ``batch`` transitions, on one torch thread (``train.torch_threads``'s default):
    measured once per size in this process (a few ms)."""
    key = (dim, tuple(hidden), batch)
    if key in _UPDATES:
        return _UPDATES[key]
    import torch

    def mlp(i: int, o: int) -> torch.nn.Sequential:
        sizes, layers = [i, *hidden, o], []
        for a, b in zip(sizes[:-1], sizes[1:]):
            layers += [torch.nn.Linear(a, b), torch.nn.ReLU()]
        return torch.nn.Sequential(*layers[:-1])

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        actor, critics = mlp(dim, dim), [mlp(2 * dim, 1), mlp(2 * dim, 1)]
        opt = torch.optim.Adam([p for m in (actor, *critics) for p in m.parameters()])
        obs = torch.randn(batch, dim)
        best = math.inf
        for rep in range(6):
            t0 = time.perf_counter()
            act = actor(obs)
            q = sum(c(torch.cat([obs, act.detach()], -1)).square().mean() for c in critics)
            pi = -critics[0](torch.cat([obs, act], -1)).mean()
            opt.zero_grad()
            (q + pi).backward()
            opt.step()
            if rep:
                best = min(best, time.perf_counter() - t0)
    finally:
        torch.set_num_threads(threads)
    _UPDATES[key] = best
    return best


def work_seconds(
    work: list[tuple[float, Resolution]], updates: list[tuple[float, tuple[int, tuple[int, ...], int]]]
) -> float:
    """Expected seconds of ``work`` ((evaluations, resolution) pairs) and ``updates`` ((gradient
    updates, size) pairs) at this machine's measured rates."""
    r = rates()
    evals = sum(
        n * (r.evaluation_s(res.pair_tests(), res.shared) + res.partition_scores / PROXIMITY_SCORES_PER_S)
        for n, res in work
    )
    return evals + sum(n * update_seconds(*size) for n, size in updates)


def job_seconds(job: JobRecord) -> float:
    """Expected seconds of one validated sweep job: its work and figures at this machine's rates plus
    what its validation cost (each job composes and checks its config again when it runs)."""
    return (
        work_seconds(job.work, job.updates)
        + (job.figures * process_rates().figure_s if job.figures else 0.0)
        + job.fixed_s
    )


STARTUP_IMPORTS = "import torch, hydra, uavrl.shell.app, uavrl.physics"
"""What every phase run as its own process imports before its work (:attr:`Rates.startup_s`)."""

_IMPORTS: dict[str, float] = {}


def import_seconds(modules: set[str]) -> dict[str, float]:
    """Seconds to import each of ``modules`` in a process that has done :data:`STARTUP_IMPORTS`
    (each after the ones before it, in sorted order), measured in one child process for those not yet
    measured here or cached (``$UAVRL_RATES`` with an ``imports`` mapping sets them; a module it
    does not name costs 0 there)."""
    if os.environ.get(RATES_ENV):
        given = json.loads(os.environ[RATES_ENV]).get("imports", {})
        return {m: float(given.get(m, 0.0)) for m in modules}
    from uavrl.shell.resources import atomic_cache_write, calibration_file, calibration_key

    path, key = calibration_file(), "imports|" + calibration_key()
    if not _IMPORTS:
        try:
            raw = json.loads(path.read_text())[key]
            if 0 <= time.time() - float(raw.pop("measured_at")) <= RATES_MAX_AGE_S:
                _IMPORTS.update({str(m): float(v) for m, v in raw.items()})
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            pass
    todo = sorted(m for m in modules if m not in _IMPORTS)
    if todo:
        import subprocess

        code = (
            f"{STARTUP_IMPORTS}\nimport importlib, json, time\nout = {{}}\nfor m in {todo!r}:\n"
            "    t = time.perf_counter(); importlib.import_module(m); out[m] = time.perf_counter() - t\n"
            "print(json.dumps(out))"
        )
        try:
            done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
            _IMPORTS.update({m: float(v) for m, v in json.loads(done.stdout.strip().splitlines()[-1]).items()})
        except (OSError, subprocess.SubprocessError, ValueError, IndexError):
            _IMPORTS.update({m: 0.0 for m in todo})  # (a library that fails to import fails its job anyway)
        atomic_cache_write(path, key, {**_IMPORTS, "measured_at": time.time()})
    return {m: _IMPORTS[m] for m in modules}


def imports_seconds(jobs: list[JobRecord], fresh: bool = False, seen: set[str] | None = None) -> float:
    """Seconds to import the libraries ``jobs`` need when they run: in a fresh process (``fresh``),
    all of them; else those this process has not imported and ``seen`` (updated) does not hold."""
    modules = set().union(*(job.imports for job in jobs)) if jobs else set()
    if not fresh:
        modules = {m for m in modules if m not in sys.modules and m not in (seen or set())}
        if seen is not None:
            seen.update(modules)
    warm_up = process_rates().first_figures_s if "matplotlib.pyplot" in modules else 0.0  # (its first figures)
    return sum(import_seconds(modules).values()) + warm_up if modules else 0.0


def duration_words(seconds: float) -> str:
    from uavrl.shell.resources import duration

    return duration(seconds)


PROGRESS_ENV = "UAVRL_PROGRESS"
"""Environment variable through which a study tells its sweep jobs (in this process or a child) the
whole study's progress: JSON with ``prog``, ``expected`` (s per job), ``started`` (wall clock, s)
and ``done`` (jobs before the current phase)."""

_COUNTED: dict[str, int] = {}
"""Jobs started under each value of :data:`PROGRESS_ENV` in this process."""


def set_progress(prog: str, expected: tuple[float, ...], started: float, done: int, lines: bool = True) -> None:
    """Announce the study's progress to the jobs of its next phase (``done`` jobs before it);
    ``lines=False``: the study shows its own bar, its jobs print no progress lines."""
    os.environ[PROGRESS_ENV] = json.dumps(
        {"prog": prog, "expected": list(expected), "started": started, "done": done, "lines": lines}
    )


def clear_progress() -> None:
    os.environ.pop(PROGRESS_ENV, None)


def progress_line(prog: str, expected: list[float], elapsed: float, k: int) -> str:
    """ "job k + 1 of n" with the time left for the whole study: the expected seconds of the jobs left,
    scaled by how the finished ones ran against their expectation (``elapsed`` s so far)."""
    before = sum(expected[:k])
    pace = elapsed / before if k and before > 0 else 1.0
    left = pace * sum(expected[k:])
    return (
        f"{prog}: job {k + 1} of {len(expected)}, {duration_words(elapsed)} elapsed, about {duration_words(left)} left"
    )


def job_starting() -> None:
    """Print the study's progress line as a sweep job starts (nothing outside a study)."""
    raw = os.environ.get(PROGRESS_ENV)
    if not raw:
        return
    try:
        p = json.loads(raw)
        expected, k = [float(x) for x in p["expected"]], int(p["done"]) + _COUNTED.get(raw, 0)
        prog, started, lines = str(p["prog"]), float(p["started"]), bool(p.get("lines", True))
    except (ValueError, KeyError, TypeError):
        return  # (a value of another version: no line rather than a wrong one)
    _COUNTED[raw] = _COUNTED.get(raw, 0) + 1
    if lines and k < len(expected):
        print(progress_line(prog, expected, max(0.0, time.time() - started), k), file=sys.stderr, flush=True)


def process_age_s() -> float:
    """Wall seconds since this process started (0 where the system does not say)."""
    try:
        with open("/proc/self/stat") as f:
            start_ticks = float(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError, AttributeError):
        return 0.0


def at_least(expected_s: float, least_s: float) -> float:
    """An estimate (s) raised to the lower bound beside it (s) where the measured rates, taken on
    another fleet or channel model, price the work below what the optimistic rates prove it needs."""
    return max(expected_s, least_s)


def expected_words(seconds: float) -> str:
    """``about 2.1 min more (2.6 min in all)``: the time left and, with what this process has spent
    so far (start-up and validation), the whole command's."""
    return f"about {duration_words(seconds)} more ({duration_words(seconds + process_age_s())} in all)"


def announce(prog: str, jobs: int, expected: tuple[float, ...], least_s: float) -> None:
    """The line before a study runs: its jobs, the expected time here (never below the lower bound:
    :func:`at_least`) and the lower bound."""
    print(
        f"{prog}: {jobs} job(s) valid; expected to take {expected_words(at_least(sum(expected), least_s))} on this machine "
        f"(from its measured rates; at least {duration_words(least_s)} of computing)",
        file=sys.stderr,
        flush=True,
    )


@contextlib.contextmanager
def transient_line(text: str, stream: TextIO | None = None) -> Iterator[None]:
    """Show ``text`` on ``stream`` (stderr) while the block runs, on a terminal only, and erase it
    after: what the block prints next (a one-line refusal, the jobs' count) stands alone. Nothing
    in a redirected stream (no escape codes in logs)."""
    stream = sys.stderr if stream is None else stream
    shown = bool(text) and stream.isatty()
    if shown:
        stream.write(text)
        stream.flush()
    try:
        yield
    finally:
        if shown:
            stream.write("\r\x1b[K")
            stream.flush()


LONG_S = 30.0
"""An evaluation of a designs file expected to take longer than this (s) says so before it starts."""


def say_if_long(prog: str, evaluations: int, res: Resolution) -> None:
    """Print the expected time of ``evaluations`` at ``res`` when over :data:`LONG_S` (the lower bound
    beside it)."""
    least = evaluations * res.least_seconds()
    if evaluations < 100 and least <= LONG_S:  # (certainly short: the rates need not be measured)
        return
    seconds = at_least(work_seconds([(evaluations, res)], []), least)
    if seconds > LONG_S:
        print(
            f"{prog}: {evaluations:,} design(s): expected to take about {duration_words(seconds)} on this machine "
            f"(from its measured rates; at least {duration_words(least)})",
            file=sys.stderr,
            flush=True,
        )
