"""Bounded resources: estimate what a request needs before computing, refuse what will not fit.

Every entry point estimates, before it opens a run folder, the memory of its largest step (one batch
of evaluations, a replay buffer, a landscape grid), the disk its outputs need and, roughly, the time
its evaluations take; a request over a limit (``limits.*``) is refused with one line that names the
key responsible and a value that would fit. The estimates are upper bounds from array sizes (bytes of
the tensors the physics allocates), not measurements; ``make bench`` measures the real peaks.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from uavrl.errors import ConfigError
from uavrl.settings import Settings, setting

GIB = 1024**3

PAIR_TESTS_PER_S = 2e11
"""Optimistic rate of (point, UAV, sample) coverage pairs per second one evaluation covers on a CPU
(the native kernel's hierarchy at report resolution does ~8e10; ``make bench``). Time estimates
divide by it, so they are lower bounds: a refusal on time is certain, never a guess."""


@dataclass(frozen=True)
class Limits(Settings):
    """``limits.*``: what a run may plan to use on this machine."""

    section = "limits"

    memory_gib: float = setting(0.0, doc="largest memory a run may plan for; 0: half of this machine's RAM",
                                unit="GiB", ge=0.0)
    disk_gib: float = setting(0.0, doc="largest output a run may plan to write; 0: 90 % of the free disk",
                              unit="GiB", ge=0.0)
    hours: float = setting(48.0, doc="longest a run may plan to compute (a lower-bound estimate)", unit="h", gt=0.0)

    def memory_bytes(self) -> int:
        return int(self.memory_gib * GIB) if self.memory_gib > 0 else machine_memory() // 2

    def disk_bytes(self, where: Path) -> int:
        if self.disk_gib > 0:
            return int(self.disk_gib * GIB)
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


def resolution_of(curve: object, spec: object, energy: object, params: object = None) -> Resolution:
    """The sizes of one evaluation of ``curve`` at coverage ``spec`` and energy settings ``energy``:
    of the largest of designs ``params`` (the longest window and span; None: the default design)."""
    from uavrl.physics.coverage import window_length

    n = spec.grid_n
    params = curve.complete(curve.default_design() if params is None else params)
    points = int(math.pi / 4 * n * n) + 4 * n
    samples = math.ceil(window_length(curve, spec, params) / spec.dt - 1e-9)
    span = float(curve.energy_span(curve.resolve_method(energy.method), params).max())
    power_samples = max(1, int(span / energy.dt))
    return Resolution(points, samples, power_samples, curve.scenario.N, curve.dim)


def check_evaluation(res: Resolution, limits: Limits, backend: str, keys: dict[str, float],
                     what: str = "one design", names: dict[str, str] | None = None) -> None:
    """Refuse a resolution whose single design does not fit in memory.

    ``keys`` gives the settings behind it (``{"coverage.dt": 0.1, "coverage.grid_n": 101,
    "energy.dt": 1.0, "curve.tau": 1000}``, any of them); the message names the largest
    contributor and a value of it that would fit, under its name in ``names`` where the setting
    has another (``{"coverage.dt": "env.dt"}`` for the training resolution).
    """
    limit = limits.memory_bytes()
    need = res.bytes_per_design(backend) + res.fixed_bytes()
    if need <= limit:
        return
    parts = {"samples": 8 * res.uavs * res.samples * 8.0, "points": 4 * res.points * 8 + 32.0 * res.points,
             "power": 24 * res.power_samples * 8.0}
    raise ConfigError(f"{what} needs about {gib(need)} at this resolution ({res.points} grid points, "
                      f"{res.samples} coverage samples, {res.power_samples} power samples) but limits.memory_gib "
                      f"allows {gib(limit)}: {_fitting_values(parts, 0.8 * limit, keys, names or {})}")


def _fitting_values(parts: dict[str, float], budget: float, keys: dict[str, float], names: dict[str, str]) -> str:
    """Settings that bring every over-sized part of an evaluation within ``budget`` bytes."""
    n = {k: names.get(k, k) for k in ("coverage.dt", "coverage.grid_n", "energy.dt", "curve.tau")}
    share = budget / len(parts)
    big = {k: v / share for k, v in parts.items() if v > share}
    fixes, tau_shrink = [], 1.0
    if "samples" in big:
        tau_shrink = max(tau_shrink, big["samples"])
        if "coverage.dt" in keys:
            fixes.append(f"{n['coverage.dt']} >= {keys['coverage.dt'] * big['samples']:.3g}")
    if "power" in big:
        tau_shrink = max(tau_shrink, big["power"])
        if "energy.dt" in keys:
            fixes.append(f"{n['energy.dt']} >= {keys['energy.dt'] * big['power']:.3g}")
    if "points" in big and "coverage.grid_n" in keys:
        fixes.append(f"{n['coverage.grid_n']} <= {max(3, int(keys['coverage.grid_n'] / math.sqrt(big['points'])))}")
    text = "use " + " and ".join(fixes) if fixes else "use a coarser resolution"
    if tau_shrink > 1.0 and "curve.tau" in keys and "points" not in big:
        text += f", or {n['curve.tau']} <= {keys['curve.tau'] / tau_shrink:.3g}"
    return text


def batch_that_fits(res: Resolution, limits: Limits, backend: str, wanted: int) -> int:
    """The largest batch <= ``wanted`` whose evaluation fits in a quarter of the memory limit
    (the rest is left to the interpreter, the networks and the outputs); at least 1."""
    room = limits.memory_bytes() / 4 - res.fixed_bytes()
    return max(1, min(wanted, int(room // max(1.0, res.bytes_per_design(backend)))))


def check_memory(need: float, limits: Limits, what: str, hint: str) -> None:
    """Refuse ``need`` bytes over ``limits.memory_gib`` with one line: ``what`` needs it, ``hint`` fits."""
    limit = limits.memory_bytes()
    if need > limit:
        raise ConfigError(f"{what} needs about {gib(need)} but limits.memory_gib allows {gib(limit)}: {hint}")


def check_disk(need: float, limits: Limits, where: Path, what: str, hint: str) -> None:
    """Refuse an output of ``need`` bytes that the disk (or ``limits.disk_gib``) cannot take."""
    limit = limits.disk_bytes(where)
    if need > limit:
        raise ConfigError(f"{what} would write about {gib(need)} but {where} has room for {gib(limit)} "
                          f"(limits.disk_gib): {hint}")


def check_time(evaluations: float, res: Resolution, limits: Limits, what: str, hint: str) -> float:
    """Refuse work that takes longer than ``limits.hours`` even at :data:`PAIR_TESTS_PER_S`;
    returns the lower-bound estimate in s."""
    seconds = evaluations * res.pair_tests() / PAIR_TESTS_PER_S
    if seconds > limits.hours * 3600:
        raise ConfigError(f"{what} ({evaluations:.3g} evaluations) takes at least {seconds / 3600:.3g} h on this "
                          f"machine but limits.hours allows {limits.hours:g} h: {hint}")
    return seconds
