"""The hot path's thread policy: small torch ops on one thread, the C kernel on the cores actually free.

Why: on a machine shared with other CPU-bound work (a neighbour's job, a joblib sweep, a cluster
node) torch's intra-op threads wait at a barrier for a thread the scheduler has parked, so a 50k-element
op that takes 0.1 ms on one thread can take 5-10 ms on two. The evaluation's torch ops (positions,
power, block tables) are of that size, so they run on one thread (:func:`torch_threads`); only
large ones (more than :data:`TORCH_PARALLEL_ELEMENTS` elements, e.g. the torch backend at
batch 64) keep torch's own count, capped at the free cores. The native kernel splits its
(design, point) range over :func:`kernel_threads` threads: no more than the free cores and no more
than the work can keep busy (:data:`KERNEL_WORK_PER_THREAD`).

"Free cores" are measured, not assumed: the cores this process may run on, less the CPU time the
*other* processes used over the last interval (``/proc/stat`` minus this process's own CPU time),
refreshed at most every :data:`REFRESH_S` seconds. Where ``/proc/stat`` cannot be read every
allowed core counts as free. ``$UAVRL_THREADS`` / ``coverage.threads`` still fix the kernel's count.
docs/performance.md has the measurements behind the thresholds.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from uavrl.core.lazy import lazy_import

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)

TORCH_PARALLEL_ELEMENTS = 4_000_000
"""Above this many elements per op (B N T positions) torch's own threads pay off; below, one thread."""

KERNEL_WORK_PER_THREAD = 2_000_000
"""Brute-force point-UAV-samples (B P N T) per kernel thread below which another thread costs more
(pool hand-off, ~50 us) than it saves: the hierarchy does ~100-400x fewer tests than that."""

REFRESH_S = 0.5
"""Free cores are re-measured when the last reading is older than this (s)."""

FIRST_SAMPLE_S = 0.05
"""Length of the first reading of the CPU counters in a process (s)."""


def allowed_cores() -> int:
    """Cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _allowed_cpu_ids() -> set[int] | None:
    try:
        return set(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None


def _read_counters() -> tuple[float, float, float] | None:
    """(wall s, busy CPU s of the cores this process may use, CPU s of this process), or None
    without ``/proc/stat``. Only the allowed cores' lines count (a container sees the host's)."""
    try:
        with open("/proc/stat", "rb") as f:
            lines = [ln.split() for ln in f if ln.startswith(b"cpu")]
    except OSError:
        return None
    ids = _allowed_cpu_ids()
    busy_ticks, seen = 0, False
    for fields in lines:
        name = fields[0].decode()
        if name == "cpu" or len(fields) < 5 or not name[3:].isdigit():
            continue
        if ids is not None and int(name[3:]) not in ids:
            continue
        ticks = [int(x) for x in fields[1:9]]
        # user nice system idle iowait irq softirq steal (guest time is inside user)
        busy_ticks += sum(ticks) - ticks[3] - ticks[4]
        seen = True
    if not seen:
        return None
    hz = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    return time.monotonic(), busy_ticks / hz, time.process_time()


def busy_elsewhere(prev: tuple[float, float, float], now: tuple[float, float, float]) -> float:
    """Cores kept busy by other processes between two readings of :func:`_read_counters`:
    (machine busy CPU time - this process's CPU time) / wall time, at least 0."""
    wall = now[0] - prev[0]
    if wall <= 0:
        return 0.0
    return max(0.0, ((now[1] - prev[1]) - (now[2] - prev[2])) / wall)


def free_from_busy(allowed: int, busy: float) -> int:
    """Cores left to this process when others keep ``busy`` cores busy: ``allowed - busy`` rounded
    to the nearest core, at least 1 and at most ``allowed``."""
    return min(allowed, max(1, allowed - math.floor(busy + 0.5)))


class _FreeCores:
    """Lazily refreshed measurement of the cores other processes leave free."""

    def __init__(self) -> None:
        self.reading: tuple[float, float, float] | None = None
        self.pid = os.getpid()
        self.value: int | None = None

    def __call__(self) -> int:
        allowed = allowed_cores()
        if allowed == 1:
            return 1
        if self.pid != os.getpid():  # a forked child measures afresh
            self.__init__()
        now = time.monotonic()
        if self.value is not None and self.reading is not None and now - self.reading[0] < REFRESH_S:
            return min(self.value, allowed)
        prev = self.reading
        if prev is None:
            prev = _read_counters()
            if prev is None:
                self.value, self.reading = allowed, (now, 0.0, 0.0)
                return allowed
            time.sleep(FIRST_SAMPLE_S)
        cur = _read_counters()
        if cur is None:
            self.value, self.reading = allowed, (now, 0.0, 0.0)
            return allowed
        self.value, self.reading = free_from_busy(allowed, busy_elsewhere(prev, cur)), cur
        return self.value


free_cores = _FreeCores()
"""``free_cores()``: cores of this process's affinity that other processes left free over the last
interval (re-measured at most every :data:`REFRESH_S` s; 1 when only one is allowed)."""


def torch_threads_for(elements: int, current: int) -> int:
    """torch threads for ops of ``elements`` elements: 1 below :data:`TORCH_PARALLEL_ELEMENTS`, else
    ``current`` capped at the free cores."""
    if elements <= TORCH_PARALLEL_ELEMENTS or current <= 1:
        return 1
    return max(1, min(current, free_cores()))


def kernel_threads(work: int, requested: int | None, default: int) -> int:
    """Threads of the native kernel for ``work`` point-UAV-samples (B P N T).

    ``requested`` (``coverage.threads`` > 0) is used as given. Otherwise ``default`` (the kernel's
    default count: ``$UAVRL_THREADS``, a sweep worker's share, or the allowed cores) capped at the
    free cores and at one thread per :data:`KERNEL_WORK_PER_THREAD` of work.
    """
    if requested:
        return max(1, int(requested))
    by_work = max(1, work // KERNEL_WORK_PER_THREAD)
    if default <= 1 or by_work <= 1:
        return 1
    return max(1, min(default, by_work, free_cores()))


POWER_BESIDE_SAMPLES = 10_000
"""Power samples (designs x samples of each design's energy span) from which the power runs beside
the coverage path: below, its ops are too small to release the GIL for long, and the thread costs
more than it saves (measured: +0.5 ms at batch 1, (41, 1 s); -21 % at batch 64)."""


def power_beside_coverage(work: Callable[[], int], power_samples: int, requested: int | None, default: int) -> bool:
    """Whether an evaluation of ``power_samples`` power samples and ``work()`` point-UAV-samples
    (asked only when the power is large enough) computes its average power on a second thread while
    its coverage path runs: only when the power has :data:`POWER_BESIDE_SAMPLES` or more and the
    kernel itself gets two threads or more (:func:`kernel_threads`: the cores are free and the work
    keeps them busy). Measured in docs/performance.md."""
    return power_samples >= POWER_BESIDE_SAMPLES and kernel_threads(work(), requested, default) >= 2


@contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with torch on ``n`` intra-op threads, then restore the previous count (a
    change costs under a microsecond)."""
    old = torch.get_num_threads()
    if n == old:
        yield
        return
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)
