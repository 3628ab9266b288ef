"""Bounded resources: estimate what a request needs before computing, refuse what will not fit.

Every entry point estimates, before it opens a run folder, the memory of its largest step (one batch
of evaluations, a replay buffer, a landscape grid), the disk its outputs need and, roughly, the time
its evaluations take; a request over a limit (``limits.*``) is refused with one line that names the
key responsible and a value that would fit. The memory estimates are upper bounds from array sizes
(bytes of the tensors the physics allocates, the networks' weights), not measurements; ``make bench``
measures the real peaks. The time estimates are lower bounds: the coverage pairs at an optimistic
rate plus the cost of one evaluation at the coarsest resolution on this machine (a calibration of
about a second, measured once and cached in ``$XDG_CACHE_HOME/uavrl/calibration.json``).
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path

from uavrl.core.errors import ConfigError
from uavrl.core.settings import Settings, setting

GIB = 1024**3

PAIR_TESTS_PER_S = 2e11
"""Optimistic rate of (point, UAV, sample) coverage pairs per second one evaluation covers on a CPU
(the native kernel's hierarchy at report resolution does ~8e10; ``make bench``). Time estimates
divide by it, so they are lower bounds: a refusal on time is certain, never a guess."""

PARTITION_OPS_PER_S = 1e10
"""Optimistic rate of the channel assignment by proximity (``scenario.assignment=proximity``):
(partition, UAV pair, sample) scores per second, about 6x the best of
:func:`uavrl.physics.interference.proximity_labels` on 2 cores (1.4e9 at N = 8, K = 4; 1.7e9 at
N = 7, K = 3; 3e8 to 4e8 at N = 5, K = 2) and about 3x the C path the native backend takes
(:func:`uavrl.physics.native.proximity_mates`: 3.6e9 at N = 8, K = 4 and 4e8 at N = 5, K = 2 per
CPU second on one core of the Zen 3 machine, 2026-12-24). Added to the coverage pairs' time, so a
lower bound too."""


MAX_GIB = 2.0**30
"""The largest memory or disk limit (an exbibyte): a larger number is a typo, not a machine."""
MAX_HOURS = 1e6
"""The longest time limit (about a century)."""


@dataclass(frozen=True)
class Limits(Settings):
    """``limits.*``: what a run may plan to use on this machine."""

    section = "limits"

    memory_gib: float = setting(
        0.0, doc="largest memory a run may plan for; 0: half of this machine's RAM", unit="GiB", ge=0.0, le=MAX_GIB
    )
    disk_gib: float = setting(
        0.0, doc="largest output a run may plan to write; 0: 90 % of the free disk", unit="GiB", ge=0.0, le=MAX_GIB
    )
    hours: float = setting(
        48.0, doc="longest a run may plan to compute (a lower-bound estimate)", unit="h", gt=0.0, le=MAX_HOURS
    )

    def memory_bytes(self) -> int:
        return int(self.memory_gib * GIB) if self.memory_gib > 0 else machine_memory() // 2

    def disk_bytes(self, where: Path) -> int:
        """Bytes a run may write under ``where``: ``disk_gib``, or 90 % of the free disk when 0."""
        return int(self.disk_gib * GIB) if self.disk_gib > 0 else free_disk(where)


def free_disk(where: Path) -> int:
    """90 % of the free bytes of the disk that holds ``where`` (or its nearest existing parent)."""
    probe = Path(where)
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return int(0.9 * shutil.disk_usage(probe).free)


def machine_memory() -> int:
    """Physical memory of this machine in bytes (8 GiB if it cannot be read)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 8 * GIB


def gib(n: float) -> str:
    return f"{n / GIB:.3g} GiB"


@dataclass(frozen=True)
class Resolution:
    """Sizes of one evaluation: grid points P, coverage samples T, power samples T_E, UAVs N, params D."""

    points: int
    samples: int
    power_samples: int
    uavs: int
    dim: int
    window_s: float = 0.0
    """The coverage window in s (the longest coverage step); 0: unknown."""
    energy_span_s: float = 0.0
    """The stretch of flight the power method samples in s (the longest energy step); 0: unknown."""
    window_follows_tau: bool = False
    """Whether the coverage window is one period of the motion (``steady``), so it scales with ``curve.tau``."""
    partition_scores: float = 0.0
    """(partition, UAV pair, sample) scores of the channel assignment by proximity per evaluation
    (S(N, K) N (N - 1) / 2 T; 0 for static channels or a single partition)."""
    shared: bool = False
    """Whether some UAVs share a channel (the SINR rule, dearer per pair than the SNR's)."""

    def bytes_per_design(self, backend: str) -> float:
        """Peak bytes one design adds to a batched evaluation."""
        n, t, p = self.uavs, self.samples, self.points
        positions = 8 * n * t * 8  # float64 (x, y) plus the polar intermediates of the kinematics
        maps = 4 * p * 8  # pc, tmax and their copies
        power = 24 * self.power_samples * 8  # positions, velocities, accelerations and terms of eq. (8)
        hierarchy = 0.0
        if backend == "torch":  # float32 top-level distance tables per UAV and the refinement's gathers
            hierarchy = (n + 4) * p * max(1, t // 400) * 4 + 4 * n * t * 8
        return positions + maps + power + hierarchy

    def fixed_bytes(self) -> float:
        """Bytes independent of the batch: the grid, its mask and the kernel's tables."""
        return 32 * self.points + 64 * 1024**2

    def pair_tests(self) -> float:
        """(point, UAV, sample) pairs of one evaluation: the work a brute force would do."""
        return float(self.points) * self.uavs * self.samples

    def least_seconds(self) -> float:
        """A lower bound on one evaluation's time in s: its coverage pairs at :data:`PAIR_TESTS_PER_S`
        and its proximity scores at :data:`PARTITION_OPS_PER_S`."""
        return self.pair_tests() / PAIR_TESTS_PER_S + self.partition_scores / PARTITION_OPS_PER_S


def resolution_of(curve: object, spec: object, energy: object, params: object = None) -> Resolution:
    """The sizes of one evaluation of ``curve`` at coverage ``spec`` and energy settings ``energy``:
    of the largest of designs ``params`` (the longest window and span; None: the default design)."""
    from uavrl.physics.coverage import window_length

    params = curve.complete(curve.default_design() if params is None else params)
    window = window_length(curve, spec, params)
    samples = math.ceil(window / spec.dt - 1e-9)
    span = float(curve.energy_span(curve.resolve_method(energy.method), params).max())
    power_samples = max(1, int(span / energy.dt))
    return Resolution(
        grid_points(spec.grid_n),
        samples,
        power_samples,
        curve.scenario.N,
        curve.dim,
        window,
        span,
        spec.window == "steady",
        partition_scores(curve.scenario, samples),
        bool(getattr(curve.scenario, "reuse", False)),
    )


def partition_scores(scenario: object, samples: int) -> float:
    """(partition, UAV pair, sample) scores the channel assignment by proximity computes per
    evaluation of ``samples`` coverage samples (0 for static channels or a single partition)."""
    if getattr(scenario, "assignment", "static") != "proximity":
        return 0.0
    from uavrl.physics.interference import partitions

    n = scenario.N
    count = len(partitions(n, scenario.n_channels))
    return 0.0 if count <= 1 else float(count) * n * (n - 1) / 2 * samples


def grid_points(n: int) -> int:
    """An upper bound on the points of the ``n`` x ``n`` grid that lie inside the disk."""
    return int(math.pi / 4 * n * n) + 4 * n


def check_evaluation(
    res: Resolution,
    limits: Limits,
    backend: str,
    keys: dict[str, float],
    what: str = "one design",
    names: dict[str, str] | None = None,
) -> None:
    """Refuse a resolution whose single design does not fit in memory.

    ``keys`` gives the settings behind it (``{"coverage.dt": 0.1, "coverage.grid_n": 101,
    "energy.dt": 1.0, "curve.tau": 1000}``, any of them); the message names the largest
    contributor and a value of it that would fit, under its name in ``names`` where the setting
    has another (``{"coverage.dt": "env.dt"}`` for the training resolution), or as the override
    template there (``{"curve.tau": "curve.box.tau=[100,{:.6g}]"}`` where tau is searched)."""
    limit = limits.memory_bytes()
    need = res.bytes_per_design(backend) + res.fixed_bytes()
    if need <= limit:
        return
    hint, fixes = _fitting_values(res, backend, limit, keys, names or {})
    raise ConfigError(
        f"{what} needs about {gib(need)} at this resolution ({res.points} grid points, "
        f"{res.samples} coverage samples, {res.power_samples} power samples) but limits.memory_gib "
        f"allows {gib(limit)}: {hint}",
        fixes,
    )


FIT_MARGIN = 0.8
"""A suggested resolution is sized to this fraction of the memory limit (the estimate is not exact)."""

MAX_OVERSHOOT = 1.9
"""A suggestion is at most this many times coarser than the least coarsening that fits the limit
itself, so that half of it never fits too (the margin alone could overshoot where the fixed tables
take most of the limit)."""


def _round(x: float, up: bool) -> float:
    """``x`` to 3 significant digits, rounded away from the side that would not fit."""
    if x <= 0:
        return x
    step = 10.0 ** (math.floor(math.log10(x)) - 2)
    return (math.ceil(x / step - 1e-9) if up else math.floor(x / step + 1e-9)) * step


def _coarser(res: Resolution, keys: dict[str, float], changes: dict[str, float]) -> Resolution | None:
    """An upper bound on the sizes of ``res`` with the settings ``changes`` (new values of keys of
    ``keys``), or None where a value is outside its range (a step longer than what it samples)."""
    samples, power, points = float(res.samples), float(res.power_samples), res.points
    window, span = res.window_s, res.energy_span_s
    if "curve.tau" in changes:  # the sampled span scales with tau, and so does a steady window
        f = changes["curve.tau"] / keys["curve.tau"]
        if not 0 < f:
            return None
        power, span = (power + 1) * f, span * f
        if res.window_follows_tau:
            samples, window = samples * f, window * f
    if "coverage.dt" in changes:
        samples = samples * keys["coverage.dt"] / changes["coverage.dt"]
    if "energy.dt" in changes:
        power = (power + 1) * keys["energy.dt"] / changes["energy.dt"]
    if "coverage.grid_n" in changes:
        if changes["coverage.grid_n"] < 3:
            return None
        points = grid_points(int(changes["coverage.grid_n"]))
    dt, edt = changes.get("coverage.dt", keys.get("coverage.dt")), changes.get("energy.dt", keys.get("energy.dt"))
    if (window and dt is not None and dt > window) or (span and edt is not None and edt > span):
        return None
    return Resolution(
        points,
        math.ceil(samples - 1e-9),
        max(1, math.ceil(power - 1e-9)),
        res.uavs,
        res.dim,
        window,
        span,
        res.window_follows_tau,
    )


_COARSER_IS_LARGER = {"coverage.dt": True, "energy.dt": True, "coverage.grid_n": False, "curve.tau": False}
"""Whether a coarser (smaller) evaluation has a larger value of the key (a longer step) or a smaller one."""


def _value_at(keys: dict[str, float], key: str, f: float) -> float:
    """``key`` coarsened by the factor ``f`` >= 1 (a step ``f`` times longer, a grid or tau ``f`` times smaller)."""
    v = keys[key] * f if _COARSER_IS_LARGER[key] else keys[key] / f
    return float(math.floor(v)) if key == "coverage.grid_n" else v


def _fit(
    res: Resolution, backend: str, keys: dict[str, float], which: tuple[str, ...], target: float, limit: float
) -> dict[str, float] | None:
    """The least common coarsening of the keys ``which`` that brings one design within ``target``
    bytes, as the values a message prints (rounded to 3 digits on the safe side), each checked
    against the same estimate and ``limit``; None if no value in range fits."""

    def need(changes: dict[str, float]) -> float:
        r = _coarser(res, keys, changes)
        return math.inf if r is None else r.bytes_per_design(backend) + r.fixed_bytes()

    def at(f: float) -> dict[str, float]:
        return {k: _value_at(keys, k, f) for k in which}

    def least(goal: float) -> float | None:  # the least coarsening factor within ``goal`` bytes
        lo, hi = 1.0, 2.0
        while need(at(hi)) > goal:
            hi *= 2.0
            if hi > 1e12 or _coarser(res, keys, at(hi)) is None:
                return None
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            lo, hi = (lo, mid) if need(at(mid)) <= goal else (mid, hi)
        return hi

    f = least(target)
    if f is None:
        return None
    if target < limit:  # the margin, but never so coarse that half the coarsening would fit as well
        f_limit = least(limit)
        f = min(f, MAX_OVERSHOOT * f_limit) if f_limit is not None else f
    shown = {k: (v if k == "coverage.grid_n" else _round(v, up=_COARSER_IS_LARGER[k])) for k, v in at(f).items()}
    return shown if need(shown) <= limit else None


Fix = tuple[tuple[str, str], ...]
"""The overrides ``(key, value)`` of one suggested fix (:attr:`uavrl.core.errors.ConfigError.fixes`)."""


def _fitting_values(
    res: Resolution, backend: str, limit: float, keys: dict[str, float], names: dict[str, str]
) -> tuple[str, Fix]:
    """Settings that bring one design of ``res`` within the memory ``limit``: each alone where one
    suffices (the largest part first), else the over-sized parts together, then ``curve.tau``
    alone; every value printed is checked against the same estimate (:func:`_fit`). Returns the
    hint and the overrides of its first fix."""
    for target in (FIT_MARGIN * limit, limit):  # a margin where one fits, else the limit itself
        fixes = _fits_within(res, backend, target, limit, keys)
        if fixes:
            first = tuple(_override(names.get(k, k), v) for k, v in fixes[0].items())
            return (
                "use " + ", or ".join(" and ".join(_shown(names.get(k, k), k, v) for k, v in f.items()) for f in fixes),
                first if all(" " not in k for k, _ in first) else (),
            )
    least = _round((res.bytes_per_design(backend) + res.fixed_bytes()) / GIB, True)
    return (
        f"no coarser resolution fits: the fixed tables alone need {gib(res.fixed_bytes())}; raise "
        f"limits.memory_gib (>= {least:.3g})",
        (("limits.memory_gib", f"{least:.3g}"),),
    )


def _fits_within(
    res: Resolution, backend: str, target: float, limit: float, keys: dict[str, float]
) -> list[dict[str, float]]:
    """The suggestions of :func:`_fitting_values` sized to ``target`` bytes (none: [])."""
    parts = {
        "coverage.dt": 8 * res.uavs * res.samples * 8.0,
        "coverage.grid_n": 4 * res.points * 8 + 32.0 * res.points,
        "energy.dt": 24 * res.power_samples * 8.0,
    }
    order = sorted((k for k in parts if k in keys), key=lambda k: -parts[k])
    alone = [f for f in (_fit(res, backend, keys, (k,), target, limit) for k in order) if f is not None]
    if not alone:
        share = target / len(parts)
        big = tuple(k for k in order if parts[k] > share) or tuple(order)
        joint = _fit(res, backend, keys, big, target, limit) if len(big) > 1 else None
        alone = [joint] if joint is not None else []
    tau = _fit(res, backend, keys, ("curve.tau",), target, limit) if "curve.tau" in keys else None
    return alone + ([tau] if tau is not None else [])


def _override(name: str, value: float) -> tuple[str, str]:
    """A suggested setting as the override ``(key, value)`` that sets it (a template filled in)."""
    if "{" in name:
        key, _, shown = name.format(value).partition("=")
        return key, shown
    return name, (str(int(value)) if float(value).is_integer() else f"{value:.6g}")


def _shown(name: str, key: str, value: float) -> str:
    """One suggested setting: ``name >= value`` (``<=`` where a coarser evaluation has a smaller
    value), or, where ``name`` is an override template (``curve.box.tau=[100,{:.6g}]``), it filled in."""
    if "{" in name:
        return name.format(value)
    return f"{name} {'>=' if _COARSER_IS_LARGER[key] else '<='} {value:.6g}"


def batch_that_fits(res: Resolution, limits: Limits, backend: str, wanted: int) -> int:
    """The largest batch <= ``wanted`` whose evaluation fits in a quarter of the memory limit
    (the rest is left to the interpreter, the networks and the outputs); at least 1."""
    room = limits.memory_bytes() / 4 - res.fixed_bytes()
    return max(1, min(wanted, int(room // max(1.0, res.bytes_per_design(backend)))))


def grid_hint(key: str, fit: int, dim: int, instead: str) -> str:
    """What to do about a grid of ``dim`` searched parameters that does not fit: ``use <key> <= fit``,
    or, where not even 2 points per parameter fit, ``instead`` (fewer parameters, another method)."""
    if fit >= 2:
        return f"use {key} <= {fit}"
    return f"not even 2 points per parameter fit {dim} searched parameters: {instead}"


def grid_fix(key: str, fit: int) -> Fix:
    """The override of :func:`grid_hint`'s fix (none where not even 2 points per parameter fit)."""
    return ((key, str(fit)),) if fit >= 2 else ()


def check_memory(need: float, limits: Limits, what: str, hint: str, fixes: Fix = ()) -> None:
    """Refuse ``need`` bytes over ``limits.memory_gib`` with one line: ``what`` needs it, ``hint`` fits
    (``fixes``: the overrides of its fix, :attr:`uavrl.core.errors.ConfigError.fixes`)."""
    limit = limits.memory_bytes()
    if need > limit:
        raise ConfigError(f"{what} needs about {gib(need)} but limits.memory_gib allows {gib(limit)}: {hint}", fixes)


def check_disk(need: float, limits: Limits, where: Path, what: str, hint: str) -> None:
    """Refuse an output of ``need`` bytes that the disk (or ``limits.disk_gib``) cannot take."""
    limit = limits.disk_bytes(where)
    if need > limit:
        fixes: Fix = ()
        if limits.disk_gib > 0 and need <= free_disk(where):  # the limit, not the disk, is what refuses
            wanted = f"{_round(need / GIB, True):.3g}"
            hint, fixes = f"use limits.disk_gib >= {wanted}, or {hint}", (("limits.disk_gib", wanted),)
        raise ConfigError(
            f"{what} would write about {gib(need)} but {where} has room for {gib(limit)} (limits.disk_gib): {hint}",
            fixes,
        )


FIGURE_BYTES = 1024**2
"""Upper bound of one PNG figure a run writes (measured: 0.02-0.43 MB at the figures' dpi)."""

RUN_FILES_BYTES = 256 * 1024
"""``config.yaml``, ``run.json``, ``result.json`` and the lock of a run folder, together."""

LOG_BYTES_PER_ITERATION = 2048
"""The logger's scalars of one training iteration (about 20 CSV rows of ~40 bytes, and slack)."""


@dataclass(frozen=True)
class Outputs:
    """What a planned run will write: ``bytes`` in all, ``what`` (the message's subject), ``hint``
    (what would fit) and the ``limits`` it runs under. Checked before the run folder exists."""

    bytes: float
    limits: Limits
    what: str
    hint: str
    figures: int = 0
    """PNG figures among them (what their drawing costs is part of the run's expected time)."""


TRACE_POINT_BYTES = 160
"""One point of a result's trace (an improvement of the best) in result.json, with slack."""

RECORD_BYTES = 4096
"""One validated design (a candidate) in result.json, with its scores and the covering bound."""


def solver_outputs(
    evaluations: int, validated: int, figures: int, limits: Limits, what: str, hint: str, extra: float = 0.0
) -> Outputs:
    """A solver's run folder: result.json (a trace point per evaluation at most, a record per
    validated design), ``figures`` PNG figures, ``extra`` bytes of arrays and the run's files."""
    result = evaluations * TRACE_POINT_BYTES + (validated + 2) * RECORD_BYTES
    return Outputs(result + figures * FIGURE_BYTES + extra + RUN_FILES_BYTES, limits, what, hint, figures)


def mlp_parameters(inputs: int, hidden: tuple[int, ...], outputs: int) -> int:
    """Weights and biases of a multilayer perceptron ``inputs -> hidden... -> outputs``."""
    sizes = [inputs, *hidden, outputs]
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))


def checkpoint_bytes(dim: int, hidden: tuple[int, ...], frames: int, frame_bytes: float) -> float:
    """A training checkpoint: the actor (dim -> hidden -> dim) and two critics (2 dim -> hidden -> 1),
    each online, target and Adam's two moments (float32), a replay buffer of ``frames`` frames of
    ``frame_bytes`` each, and 64 KiB for the tracker, the RNG states and the file format."""
    actor = mlp_parameters(dim, hidden, dim)
    critic = mlp_parameters(2 * dim, hidden, 1)
    return 4 * 4.0 * (actor + 2 * critic) + frames * frame_bytes + 64 * 1024


PLAUSIBLE_OVERHEAD_S = 0.05
"""More than any machine needs per evaluation beyond its coverage pairs: work within ``limits.hours``
even at this cost is accepted without calibrating."""
CALIBRATION_ENV = "UAVRL_EVAL_OVERHEAD_S"
"""Environment variable that sets the per-evaluation cost in s instead of measuring it."""


def calibration_file() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "uavrl" / "calibration.json"


def calibration_key() -> str:
    import platform

    import torch

    import uavrl

    return (
        f"{platform.node()}|{platform.machine()}|{os.cpu_count()}|torch {torch.__version__}|"
        f"uavrl {getattr(uavrl, '__version__', '?')}|threads {torch.get_num_threads()}"
    )


def measure_overhead_s(batch: int = 64, repeats: int = 5) -> float:
    """Seconds per design of a batched evaluation at the coarsest resolution (a 5 x 5 grid, a
    handful of samples): the least any evaluation costs on this machine, halved to stay a lower bound
    under load. Takes about a second."""
    import time

    import torch

    from uavrl.physics import Scenario, evaluate_designs
    from uavrl.physics.coverage import CoverageSpec
    from uavrl.physics.curves import make_curve
    from uavrl.physics.evaluator import EnergySpec

    curve = make_curve("spiral", Scenario())
    params = torch.tensor([[0.77, 13.4163]], dtype=torch.float64).repeat(batch, 1)
    params[:, 0] += torch.linspace(-0.05, 0.05, batch, dtype=torch.float64)
    spec, energy = CoverageSpec(grid_n=5, dt=200.0), EnergySpec()
    evaluate_designs(curve, params, energy, spec, "cpu")  # warm-up: first-call costs are not per evaluation
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        evaluate_designs(curve, params, energy, spec, "cpu")
        best = min(best, time.perf_counter() - t0)
    return 0.5 * best / batch


def evaluation_overhead_s() -> float:
    """The per-evaluation cost of this machine in s (``$UAVRL_EVAL_OVERHEAD_S``, else measured once
    with :func:`measure_overhead_s` and cached per machine, torch and uavrl version)."""
    import json

    from uavrl.core.errors import as_number

    if os.environ.get(CALIBRATION_ENV):
        value = as_number(CALIBRATION_ENV, os.environ[CALIBRATION_ENV])
        if value < 0:
            raise ConfigError(f"{CALIBRATION_ENV}={value:g}: allowed a number of seconds >= 0")
        return value
    path, key = calibration_file(), calibration_key()
    try:
        value = float(json.loads(path.read_text())[key])
        if math.isfinite(value) and value >= 0:
            return value
    except (OSError, ValueError, KeyError, TypeError):
        pass
    value = measure_overhead_s()
    atomic_cache_write(path, key, value)
    return value


def atomic_cache_write(path: Path, key: str, value: object) -> None:
    """Set ``key`` of the JSON cache ``path`` to ``value`` (written through a temporary file; an
    unreadable cache starts anew, an unwritable one is left: measured again next time)."""
    import json

    try:
        cache = json.loads(path.read_text())
    except (OSError, ValueError):
        cache = {}
    try:
        from uavrl.shell.runs import atomic_write, strict_json

        atomic_write(path, strict_json({**(cache if isinstance(cache, dict) else {}), key: value}))
    except (OSError, ValueError):
        pass


@dataclass
class JobRecord:
    """One job of a sweep as its validation saw it: the work it checked and what composing and
    checking it cost (s), which the job pays again when it runs (:mod:`uavrl.shell.estimates`)."""

    work: list[tuple[float, Resolution]]
    updates: list[tuple[float, tuple[int, tuple[int, ...], int]]]
    fixed_s: float
    figures: int = 0
    imports: frozenset[str] = frozenset()
    """Libraries the job imports only when it runs (an optimiser's, TorchRL's training parts)."""


@dataclass
class TimeLedger:
    """The evaluations of every :func:`check_time` made while it is open (:func:`time_ledger`),
    so that work checked job by job can be checked as a whole: a comparison, a reproduction, a plan."""

    evaluations: float = 0.0
    pair_seconds: float = 0.0
    """Sum of evaluations x their least time, :meth:`Resolution.least_seconds` (s)."""
    sure_evaluations: float = 0.0
    """The evaluations certain to be made: work whose size is known only as a bound (a front's
    validation) is not counted, since a run may make far fewer."""
    sure_pair_seconds: float = 0.0
    """Sum of the certain evaluations x their least time (s): a true lower bound on the work."""
    parent: TimeLedger | None = field(default=None, repr=False)
    """The ledger open around this one: it sees everything this one records."""
    work: list[tuple[float, Resolution]] = field(default_factory=list, repr=False)
    """Every (evaluations, resolution) checked: what :mod:`uavrl.shell.estimates` times at this machine's rates."""
    updates: list[tuple[float, tuple[int, tuple[int, ...], int]]] = field(default_factory=list, repr=False)
    """Every (gradient updates, (parameters, hidden layers, batch)) of a training checked."""
    jobs: list[JobRecord] = field(default_factory=list, repr=False)
    """The sweep jobs validated (:func:`uavrl.shell.app.validate_sweep`), in run order."""
    figures: int = 0
    """PNG figures the checked runs write."""
    imports: set[str] = field(default_factory=set, repr=False)
    """Libraries the checked runs import when they run (:func:`note_imports`)."""

    def add(self, evaluations: float, res: Resolution, expected: float | None = None) -> None:
        """Record ``evaluations`` at ``res`` for the bound, and ``expected`` of them (all, if None) for the
        estimate: work whose size is known only as a bound (a front's validation) is timed as expected."""
        self.evaluations += evaluations
        self.pair_seconds += evaluations * res.least_seconds()
        if expected is None:
            self.sure_evaluations += evaluations
            self.sure_pair_seconds += evaluations * res.least_seconds()
        self.work.append((evaluations if expected is None else expected, res))
        if self.parent is not None:
            self.parent.add(evaluations, res, expected)

    def add_updates(self, updates: float, size: tuple[int, tuple[int, ...], int]) -> None:
        self.updates.append((updates, size))
        if self.parent is not None:
            self.parent.add_updates(updates, size)

    def add_imports(self, modules: tuple[str, ...]) -> None:
        self.imports.update(modules)
        if self.parent is not None:
            self.parent.add_imports(modules)

    def add_figures(self, figures: int) -> None:
        self.figures += figures
        if self.parent is not None:
            self.parent.add_figures(figures)

    def add_job(self, job: JobRecord) -> None:
        self.jobs.append(job)
        if self.parent is not None:
            self.parent.add_job(job)


def current_ledger() -> TimeLedger | None:
    """The innermost open :func:`time_ledger` (None outside one)."""
    return _LEDGER.get()


def note_imports(*modules: str) -> None:
    """Record in the open ledger the libraries a checked run imports only when it runs (importing
    them is part of its expected time, :mod:`uavrl.shell.estimates`)."""
    ledger = _LEDGER.get()
    if ledger is not None:
        ledger.add_imports(modules)


def note_updates(updates: float, dim: int, hidden: tuple[int, ...], batch: int) -> None:
    """Record a training's gradient updates (``dim`` parameters, ``hidden`` layers, ``batch``
    transitions) in the open ledger, for the estimate of its time."""
    ledger = _LEDGER.get()
    if ledger is not None:
        ledger.add_updates(updates, (dim, tuple(hidden), batch))


_LEDGER: ContextVar[TimeLedger | None] = ContextVar("uavrl_time_ledger", default=None)


@contextmanager
def time_ledger() -> Iterator[TimeLedger]:
    """Collect the work of every :func:`check_time` made inside the block."""
    ledger = TimeLedger(parent=_LEDGER.get())
    token = _LEDGER.set(ledger)
    try:
        yield ledger
    finally:
        _LEDGER.reset(token)


def duration(seconds: float) -> str:
    """``seconds`` in words for a message: ``0.4 s``, ``12 s``, ``3.5 min``, ``2.1 h``."""
    if seconds < 10:
        return f"{seconds:.2g} s"
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


def check_total_time(ledger: TimeLedger, limits: Limits, what: str, hint: str, calibrate: bool = False) -> float:
    """Refuse the work of a whole ledger (every job of a plan, say, each already within
    ``limits.hours`` on its own) when together it takes longer than ``limits.hours``: the same lower
    bound as :func:`check_time` (coverage pairs at :data:`PAIR_TESTS_PER_S` plus this machine's
    per-evaluation cost where it could matter, or always with ``calibrate``: what a user is told),
    with work known only as a bound taken at its bound. Returns the true lower bound in s: the
    same, of the work certain to be made (:attr:`TimeLedger.sure_evaluations`)."""
    limit = limits.hours * 3600
    seconds, sure = ledger.pair_seconds, ledger.sure_pair_seconds
    if calibrate or seconds <= limit < seconds + ledger.evaluations * PLAUSIBLE_OVERHEAD_S:
        per = evaluation_overhead_s()
        seconds += ledger.evaluations * per
        sure += ledger.sure_evaluations * per
    if seconds > limit:
        bounded = ledger.sure_evaluations < ledger.evaluations
        size = f"{'up to ' if bounded else ''}{ledger.evaluations:,.0f} evaluations"
        raise ConfigError(
            f"{what} ({size}) take at least {seconds / 3600:.3g} h on this machine together"
            f"{' at that size' if bounded else ''} but limits.hours allows {limits.hours:g} h: {hint}"
        )
    return sure


def check_time(
    evaluations: float,
    res: Resolution,
    limits: Limits,
    what: str,
    hint: str | Callable[[float], str],
    expected: float | None = None,
) -> float:
    """Refuse work that takes longer than ``limits.hours`` even at :data:`PAIR_TESTS_PER_S` plus this
    machine's per-evaluation cost (:func:`evaluation_overhead_s`, measured only when it could
    matter); returns the lower-bound estimate in s. ``hint`` may be a function of the lower-bound
    seconds per evaluation (to say what would fit). ``expected``: how many of the ``evaluations`` the
    work is expected to make, where they are a bound (what the printed estimate times)."""
    limit = limits.hours * 3600
    per = res.least_seconds()
    if evaluations * per <= limit < evaluations * (per + PLAUSIBLE_OVERHEAD_S):
        per += evaluation_overhead_s()
    seconds = evaluations * per
    ledger = _LEDGER.get()
    if ledger is not None:
        ledger.add(evaluations, res, expected)
    if seconds > limit:
        hint = hint(per) if callable(hint) else hint
        raise ConfigError(
            f"{what} ({evaluations:.3g} evaluations) takes at least {seconds / 3600:.3g} h on this "
            f"machine but limits.hours allows {limits.hours:g} h: {hint}"
        )
    return seconds
