"""The CPU kernel of the coverage maps: ``outage.c``, compiled on first use and loaded with ctypes.

Why C: the maps need, per (design, point), the covered count and the longest outage run over T
samples. The block hierarchy (see :func:`uavrl.physics.coverage.outage_maps`) leaves 30-400x
fewer tests than the brute force, but in torch ops each test pays ~10-40 ns of gathers and
bookkeeping. The kernel walks the same hierarchy per point in time order, keeping the run
statistics in registers, with grid rows cut into tiles that are decided as a whole at the top
level. Exact at the sample level (the brute force's float64 test d^2 <= R^2; see the comment at
the top of ``outage.c``).

Interrupts: a long call from the main thread runs the kernel on a helper thread while the main
thread waits where Python's signal handlers run (:func:`_call`), so a SIGINT / SIGTERM reaches
:mod:`uavrl.core.interrupt` at once; it requests a stop (:mod:`uavrl.core.stop`), which sets the kernel's
own flag (``uavrl_set_stop``); the kernel reads it once per top block and returns early, and the
call raises :class:`uavrl.core.stop.Interrupted`. A short call (below :data:`BESIDE_WORK`) runs where it
is: it ends within a fraction of a second whatever its data, and the hand-off would cost it more.

The library is built with the system C compiler (``$CC``, else ``cc``) into
``$UAVRL_CACHE_DIR`` (default ``~/.cache/uavrl``) under a name that hashes the source, the
compiler, the flags and the machine type, so a changed source or compiler rebuilds and concurrent processes never
load a half-written file (it is written under a temporary name and renamed).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cache, lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from uavrl.core.lazy import lazy_import
import uavrl.core.stop as stop
from uavrl.physics.threads import kernel_threads

torch = lazy_import("torch", globals())  # imported on first use (uavrl/core/lazy.py)
if TYPE_CHECKING:
    from torch import Tensor

SOURCE = Path(__file__).with_name("outage.c")
FLAGS = ("-O3", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math", "-fno-math-errno", "-std=gnu99", "-pthread")
MAX_UAVS = 64  # UAVRL_MAX_UAVS in outage.c
RECORD = 7  # doubles per (block, UAV) table entry (REC in outage.c)
TABLE_GRAIN = 200_000  # samples of block tables worth a thread of their own (measured: 50 000 are not)
MAX_LEVELS = 64  # block levels (uavrl_block_table's limit)
MAX_TILE = 16  # points per tile (at most UAVRL_MAX_TILE in outage.c)
TILE_RADIUS = 0.1  # largest tile half-width as a fraction of the coverage radius R
GRAIN_TILES = 8  # (design, tile) pairs a kernel thread takes at a time
GRAIN_POINTS = 32  # (design, point) pairs a kernel thread takes at a time under the SINR rule
STOPPED = 3  # UAVRL_STOPPED in outage.c: a stop was requested and the call returned early
BESIDE_WORK = 1 << 30
"""Point-UAV-samples of a kernel call (block-table samples times :data:`TABLE_COST`) from which it
runs beside the main thread (:func:`_call`). Below it, a call that had to test every sample (about
1 ns each on one core here) still ends within a second; above it, the hand-off (measured on 2 cores:
0.04 ms for an empty call and 0.1 ms on a 0.8 ms kernel call at a load of 4, 6-13 ms at a load of 7,
as the two wake-ups wait for a core) is a small share of the 0.1 s or more such a call takes."""
TABLE_COST = 32  # a block-table sample costs about as much as this many point-UAV-sample tests


class NativeUnavailable(RuntimeError):
    """The kernel could not be built or loaded (no C compiler, or it failed)."""


def cache_dir() -> Path:
    """Folder that holds the built library: ``$UAVRL_CACHE_DIR`` or ``~/.cache/uavrl``."""
    return Path(os.environ.get("UAVRL_CACHE_DIR") or Path.home() / ".cache" / "uavrl")


def _writable_dir() -> Path:
    """:func:`cache_dir`, or a per-user folder in the temp dir when that cannot be created."""
    for d in (cache_dir(), Path(tempfile.gettempdir()) / f"uavrl-{os.getuid() if hasattr(os, 'getuid') else 'user'}"):
        try:
            d.mkdir(parents=True, exist_ok=True)
            if os.access(d, os.W_OK):
                return d
        except OSError:
            continue
    raise NativeUnavailable(f"no writable folder for the built kernel (tried {cache_dir()} and the temp dir)")


def _compiler() -> str:
    cc = os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise NativeUnavailable(f"no C compiler found (looked for {cc!r}; set CC)")
    return cc


def _build(defines: tuple[str, ...] = ()) -> Path:
    cc = _compiler()
    flags = (*FLAGS, *defines)
    try:
        version = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        raise NativeUnavailable(f"{cc} --version failed: {e}") from e
    stamp = f"{version}|{' '.join(flags)}|{platform.machine()}|{platform.system()}".encode()
    key = hashlib.sha256(SOURCE.read_bytes() + stamp).hexdigest()[:16]
    name = f"uavrl_outage_{key}.so"
    if (cache_dir() / name).exists():
        return cache_dir() / name
    target = _writable_dir() / name
    if target.exists():
        return target
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=target.parent)
    os.close(fd)
    try:
        try:
            r = subprocess.run([cc, *flags, "-o", tmp, str(SOURCE), "-lm"], capture_output=True, text=True, check=False)
        except OSError as e:
            raise NativeUnavailable(f"running {cc} failed: {e}") from e
        if r.returncode:
            raise NativeUnavailable(f"compiling {SOURCE.name} failed: {r.stderr.strip()[:500]}")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


@lru_cache(maxsize=1)
def _loaded() -> ctypes.CDLL | NativeUnavailable:
    """The kernel, or why it is unavailable: either is kept, so a failed build is not retried on
    every call (``library.cache_clear()`` forgets it)."""
    try:
        return _load()
    except NativeUnavailable as e:
        return e


def library() -> ctypes.CDLL:
    """The loaded kernel (built first if needed); raises :class:`NativeUnavailable`."""
    got = _loaded()
    if isinstance(got, NativeUnavailable):
        raise got
    return got


library.cache_clear = _loaded.cache_clear  # type: ignore[attr-defined]


ISAS: dict[str, tuple[str, tuple[str, ...]]] = {
    "x86-64-v4": (
        '__attribute__((target("arch=x86-64-v4")))',
        ("avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"),
    ),
    "avx2": ('__attribute__((target("avx2")))', ("avx2",)),
    "baseline": ("", ()),
}
"""The instruction sets the SINR routines are cloned for on x86-64 Linux with GCC (the CPU's best is
chosen at load): the target attribute of a build for that set alone and the CPU flags it needs."""


def cpu_info() -> dict[str, str]:
    """The first CPU's entries in /proc/cpuinfo (``model name``, ``cpu family``, ``flags``, ...;
    empty where the file is not there)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return {}
    out: dict[str, str] = {}
    for line in text.splitlines():
        if not line.strip():
            if out:
                break
            continue
        key, _, value = line.partition(":")
        out.setdefault(key.strip(), value.strip())
    return out


def cpu_flags() -> frozenset[str]:
    """The CPU's feature flags as Linux lists them (empty where /proc/cpuinfo is not there)."""
    return frozenset(cpu_info().get("flags", "").split())


def _lacks(isa: str) -> str:
    """Why this machine cannot run the build for ``isa`` of :data:`ISAS` ("" where it can)."""
    if platform.machine() != "x86_64" or platform.system() != "Linux":
        return f"the {isa} build is for x86-64 Linux, not {platform.machine()} {platform.system()}"
    missing = set(ISAS[isa][1]) - cpu_flags()
    return f"this CPU lacks {', '.join(sorted(missing))} for the {isa} build" if missing else ""


def best_isa() -> str:
    """The widest set of :data:`ISAS` this CPU has: the clone the default build runs here (with
    GCC 12 or later; ``x86-64-v4`` falls back to ``avx2`` with an older GCC)."""
    if _lacks("baseline"):
        return "none (not x86-64 Linux: one build, no clones)"
    return next(isa for isa in ISAS if not _lacks(isa))


def library_for(isa: str) -> ctypes.CDLL:
    """A build of the kernel whose vector routines target one instruction set of :data:`ISAS` only
    (the clones the default build chooses among), for checks that every clone computes the same.
    Raises :class:`NativeUnavailable` off x86-64 Linux, where the compiler cannot build it or where
    this CPU lacks the set."""
    if isa not in ISAS:
        raise ValueError(f"isa must be one of {sorted(ISAS)}, got {isa!r}")
    if reason := _lacks(isa):
        raise NativeUnavailable(reason)
    return _load((f"-DUAVRL_ONE_TARGET={ISAS[isa][0]}",))


def _load(defines: tuple[str, ...] = ()) -> ctypes.CDLL:
    try:
        lib = ctypes.CDLL(str(_build(defines)))
    except OSError as e:
        raise NativeUnavailable(f"loading the outage kernel failed: {e}") from e
    i64, ptr = ctypes.c_int64, ctypes.c_void_p
    lib.uavrl_block_table.argtypes = [ptr, i64, i64, i64, ptr, ctypes.c_double, ptr, i64, i64, i64]
    lib.uavrl_block_table.restype = ctypes.c_int
    lib.uavrl_sinr_table.argtypes = [
        ptr,
        i64,
        i64,
        i64,
        ptr,
        ctypes.c_double,
        ctypes.c_double,
        ptr,
        i64,
        ptr,
        ptr,
        i64,
        i64,
    ]
    lib.uavrl_sinr_table.restype = ctypes.c_int
    lib.uavrl_proximity_mates.argtypes = [ptr, i64, i64, ptr, i64, i64, i64, ptr]
    lib.uavrl_proximity_mates.restype = ctypes.c_int
    lib.uavrl_block_mates.argtypes = [ptr, i64, i64, i64, ptr, ptr, ptr, ptr, i64, i64]
    lib.uavrl_block_mates.restype = None
    lib.uavrl_tiles.argtypes = [ptr, i64, i64, ctypes.c_double, ptr]
    lib.uavrl_tiles.restype = i64
    lib.uavrl_outage_stats.argtypes = [
        ptr,
        ptr,
        i64,
        ptr,
        ptr,
        i64,
        ptr,
        ptr,
        i64,
        i64,
        i64,
        ctypes.c_double,
        ctypes.c_int,
        i64,
        i64,
        ptr,
        ptr,
        ptr,
    ]
    lib.uavrl_outage_stats.restype = ctypes.c_int
    lib.uavrl_outage_stats_threads.argtypes = [
        ptr,
        ptr,
        i64,
        ptr,
        ptr,
        i64,
        ptr,
        ptr,
        i64,
        i64,
        i64,
        ctypes.c_double,
        ctypes.c_int,
        i64,
        i64,
        ctypes.c_int,
        ptr,
        ptr,
        ptr,
        ptr,
        ptr,
        ptr,
        ptr,
        ptr,
        ptr,
    ]
    lib.uavrl_outage_stats_threads.restype = ctypes.c_int
    lib.uavrl_set_stop.argtypes = [ctypes.c_int]
    lib.uavrl_set_stop.restype = None
    stop.on_change(lambda on: lib.uavrl_set_stop(int(on)))  # the kernel's flag follows the stop request
    return lib


_R = TypeVar("_R")


def _call(call: Callable[[], _R], work: int) -> _R:
    """``call()``, a kernel call of ``work`` point-UAV-samples: from :data:`BESIDE_WORK` on, and in
    the main thread, on a helper thread while the main thread waits for it, so that Python's signal
    handlers run during the wait (they run only in the main thread, and never during a C call) and
    a stop requested there reaches the kernel's flag at once; otherwise where it is."""
    if work < BESIDE_WORK or threading.current_thread() is not threading.main_thread():
        return call()
    return _pool(1, os.getpid(), "uavrl-beside").submit(call).result()


def _raise_stopped(what: str) -> None:
    """The kernel returned early (:data:`STOPPED`): raise the stop's :class:`~uavrl.core.stop.Interrupted`."""
    stop.check()
    raise RuntimeError(f"{what} stopped without a stop request")


def check_levels(levels: tuple[int, ...]) -> None:
    """Block sizes in samples must be positive, coarsest first, each a multiple of the next."""
    if (
        not 1 <= len(levels) <= MAX_LEVELS
        or any(s < 1 for s in levels)
        or any(a % b for a, b in zip(levels, levels[1:]))
    ):
        raise ValueError(f"levels={levels}: 1 to {MAX_LEVELS} positive block sizes, each a multiple of the next")


def available() -> bool:
    """Whether the kernel builds and loads here."""
    try:
        library()
    except NativeUnavailable:
        return False
    return True


@cache
def _pool(threads: int, pid: int, name: str = "uavrl-outage") -> ThreadPoolExecutor:
    """One pool per process and use (``pid``: a forked child must not use its parent's dead threads)."""
    return ThreadPoolExecutor(max_workers=threads, thread_name_prefix=name)


_THREADS: int | None = None


def set_default_threads(n: int | None) -> None:
    """Threads the kernel uses when a call does not say (None: back to :func:`default_threads`'s rule).

    The environment's parallel workers call this so that their kernels share the cores instead of
    each starting one thread per core."""
    global _THREADS
    _THREADS = None if n is None else max(1, int(n))


def default_threads() -> int:
    """The kernel's thread count: :func:`set_default_threads`, else ``$UAVRL_THREADS``, else
    ``$OMP_NUM_THREADS`` (joblib's workers set it to their share of the cores), else the cores this
    process may run on. Independent of torch's own thread count (training runs torch on one thread)."""
    if _THREADS is not None:
        return _THREADS
    for var in ("UAVRL_THREADS", "OMP_NUM_THREADS"):
        env = os.environ.get(var, "").strip()
        if env.isdigit() and int(env) > 0:
            return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


LAST_WORK: dict[str, int] = {}
"""Work of the last :func:`outage_counts` call: block bound tests of points and of tiles,
single-sample tests, the number of tiles, and the threads it ran on."""


@dataclass(frozen=True)
class Sinr:
    """The shared-channel rule for :func:`outage_counts` (:mod:`uavrl.physics.interference`):
    gamma_0 (linear), H^2 (m^2), the SINR threshold (linear) and each UAV's channel label; or,
    for channels that change from sample to sample (``scenario.assignment=proximity``), ``mates``
    (B, T, N) int64: per design, sample and UAV the bit mask of the other UAVs on its channel then
    (:func:`uavrl.physics.interference.sample_mates`; ``channels`` then only gives N)."""

    gamma0: float
    h2: float
    gamma: float
    channels: tuple[int, ...]
    mates: Tensor | None = field(default=None, compare=False)


def block_table(
    xy: Tensor, levels: tuple[int, ...], radius_sq: float, threads: int = 1
) -> tuple[Tensor, Tensor, int, Tensor]:
    """The kernel's block bounds of positions ``xy`` (B, N, T, 2) in m (float64, contiguous, CPU):
    (sizes, level offsets, doubles per design, table (B, per_design)). Design b, level l, block k,
    UAV n is the record of :data:`RECORD` doubles at ``offset[l] + (k N + n) RECORD``: the centre
    of the box of the block's samples (m), then (R - r - eps)^2 or -1, (R + r + eps)^2 (m^2),
    R - r - eps, R + r + eps and r + eps (m), r the samples' largest distance from the centre
    (rounded up), R^2 = ``radius_sq``, eps = 1e-6 R + 1e-9 m (outage.c). Rows of (design, UAV) are
    split over ``threads`` where each gets at least :data:`TABLE_GRAIN` samples (a pool thread's
    wake-up costs more than a smaller share saves)."""
    check_levels(levels)
    xy = xy.detach().to("cpu", torch.float64).contiguous()
    B, N, T, _ = xy.shape
    lib = library()
    sizes = torch.tensor(levels, dtype=torch.int64)
    blocks = [-(-T // s) for s in levels]
    offset = torch.tensor([0] + [k * N * RECORD for k in blocks[:-1]], dtype=torch.int64).cumsum(0)
    per_design = sum(blocks) * N * RECORD
    tab = torch.empty(B, per_design, dtype=torch.float64)
    parts = max(1, min(threads, B * N, B * N * T // TABLE_GRAIN))

    def part(i: int) -> int:
        return lib.uavrl_block_table(
            xy.data_ptr(),
            N,
            T,
            len(levels),
            sizes.data_ptr(),
            float(radius_sq),
            tab.data_ptr(),
            per_design,
            B * N * i // parts,
            B * N * (i + 1) // parts,
        )

    codes = (
        list(_pool(parts, os.getpid()).map(part, range(parts)))
        if parts > 1
        else [_call(lambda: part(0), B * N * T * TABLE_COST)]
    )
    if STOPPED in codes:
        _raise_stopped("uavrl_block_table")
    if any(codes):
        raise RuntimeError("uavrl_block_table failed (out of memory for its scratch)")
    return sizes, offset, per_design, tab


SINR_LANES = 8  # blocks bounded together under the SINR rule (BOUND_LANES in outage.c)
SINR_RECORD = 4  # floats per (block, UAV) of the SINR table: centre x, y and half-widths x, y (SREC in outage.c)


def sinr_table(
    xy: Tensor, levels: tuple[int, ...], threads: int = 1, reach: tuple[float, float] = (0.0, 0.0)
) -> tuple[Tensor, Tensor, Tensor]:
    """The SINR kernel's float block table of positions ``xy`` (B, N, T, 2) in m (float64,
    contiguous, CPU): per design and level (N, 4, K_l + :data:`SINR_LANES` - 1 rounded down to a
    multiple of it), float32, fields centre x, centre y (m, rounded to float) and the half-widths
    of the box of the block's samples about that centre (m, widened by 2^-20 (|centre| + the
    ``reach`` of the points in that axis: the largest |x|, |y| of the points the kernel bounds
    against it) and 2e-6 of themselves, rounded up; centre 0 and infinite widths for a block with a sample that is not
    finite or a centre beyond 1e11 m: the kernel leaves such blocks undecided), so that the bounds
    of consecutive blocks are adjacent (outage.c, "Block bounds in float"). Returns the table (B,
    per_design), each level's first float (L + 1,) and the padded block counts (L,), int64; the
    padding is zero. Rows of (design, UAV) are split over ``threads`` as in :func:`block_table`."""
    check_levels(levels)
    B, N, T, _ = xy.shape
    kpad = [-(-(-(-T // int(s)) + SINR_LANES - 1) // SINR_LANES) * SINR_LANES for s in levels]
    first = torch.tensor([0] + kpad, dtype=torch.int64).mul_(N * SINR_RECORD).cumsum(0)
    kp = torch.tensor(kpad, dtype=torch.int64)
    sizes = torch.tensor(levels, dtype=torch.int64)
    per = int(first[-1])
    out = torch.empty(B, per, dtype=torch.float32)
    lib = library()
    parts = max(1, min(threads, B * N, B * N * T // TABLE_GRAIN))

    def part(i: int) -> int:
        return lib.uavrl_sinr_table(
            xy.data_ptr(),
            N,
            T,
            len(levels),
            sizes.data_ptr(),
            reach[0],
            reach[1],
            out.data_ptr(),
            per,
            first.data_ptr(),
            kp.data_ptr(),
            B * N * i // parts,
            B * N * (i + 1) // parts,
        )

    codes = (
        list(_pool(parts, os.getpid()).map(part, range(parts)))
        if parts > 1
        else [_call(lambda: part(0), B * N * T * TABLE_COST)]
    )
    if STOPPED in codes:
        _raise_stopped("uavrl_sinr_table")
    if any(codes):
        raise RuntimeError("uavrl_sinr_table failed (out of memory for its scratch)")
    return out, first, kp


PROXIMITY_GRAIN = 50_000  # samples of channels by proximity worth a thread of their own


def proximity_mates(uav_xy: Tensor, k: int, threads: int = 1) -> Tensor | None:
    """The kernel's channels by proximity: per design, sample and UAV the bit mask of the other UAVs
    on its channel, (B, T, N) int64, from positions (B, N, T, 2) in m and ``k`` channels; the same
    masks as :func:`uavrl.physics.interference.sample_mates` of
    :func:`~uavrl.physics.interference.proximity_labels` (squared distances rounded as torch rounds
    them, the first of equal scores). None where this path does not apply (fewer than 2 or more
    than 8 UAVs, a position that is not finite, or positions off the CPU): the torch path then gives them."""
    from uavrl.physics.interference import partitions

    B, N, T, _ = uav_xy.shape
    if uav_xy.device.type != "cpu" or not 2 <= N <= 8 or not bool(torch.isfinite(uav_xy).all()):
        return None
    xy = uav_xy.detach().to(torch.float64).contiguous()
    parts = torch.tensor([[int(c) for c in p] for p in partitions(N, k)], dtype=torch.int64)
    out = torch.empty(B, T, N, dtype=torch.int64)
    lib, total = library(), B * T
    n = max(1, min(threads, total // PROXIMITY_GRAIN))

    def part(i: int) -> int:
        return lib.uavrl_proximity_mates(
            xy.data_ptr(), N, T, parts.data_ptr(), parts.shape[0], total * i // n, total * (i + 1) // n, out.data_ptr()
        )

    work = total * parts.shape[0] * N * (N - 1) // 2  # pair distances read per call, about one test each
    codes = list(_pool(n, os.getpid()).map(part, range(n))) if n > 1 else [_call(lambda: part(0), work)]
    if STOPPED in codes:
        _raise_stopped("uavrl_proximity_mates")
    if any(codes):
        raise RuntimeError(f"uavrl_proximity_mates failed (code {max(codes, key=abs)})")
    return out


def mate_table(mates: Tensor, levels: tuple[int, ...], kpad: Tensor) -> tuple[Tensor, Tensor]:
    """The SINR kernel's block mates of per-sample masks ``mates`` (B, T, N) int64 (N <= 32): per
    design, level (each level's first int32 in the second tensor, (L + 1,)), UAV, union then
    intersection, and block (padded to ``kpad``, zero) the union and the intersection of the masks
    over the block's samples, int32 (the bounds read a lane's masks side by side)."""
    B, T, N = mates.shape
    if N > 32:
        raise ValueError(f"per-sample channels serve up to 32 UAVs in the native kernel, got {N}")
    first = torch.tensor([0] + kpad.tolist(), dtype=torch.int64).mul_(2 * N).cumsum(0)
    out = torch.empty(B, int(first[-1]), dtype=torch.int32)
    sizes = torch.tensor(levels, dtype=torch.int64)
    library().uavrl_block_mates(
        mates.data_ptr(), N, T, len(levels), sizes.data_ptr(), kpad.data_ptr(), first.data_ptr(), out.data_ptr(), 0, B
    )
    return out, first


def outage_counts(
    uav_xy: Tensor,
    points: Tensor,
    radius_sq: float,
    wrap: bool,
    levels: tuple[int, ...],
    threads: int | None = None,
    sinr: Sinr | None = None,
) -> tuple[Tensor, Tensor]:
    """Covered sample count and longest outage run (in samples) per design and point, int32 (B, P).

    ``uav_xy`` (B, N, T, 2) and ``points`` (P, 2) in m on the CPU; ``radius_sq`` = R^2 in m^2;
    ``levels``: block sizes in samples, coarsest first, each a multiple of the next. The work is
    split over ``threads`` (default: :func:`uavrl.physics.threads.kernel_threads` of
    :func:`default_threads`, the work size and the free cores); ctypes releases the GIL while the
    kernel runs. ``sinr``: the shared-channel rule (``uavrl_sinr_stats``, per point, no tiles)
    instead of the disk.
    """
    if uav_xy.device.type != "cpu":
        raise ValueError(f"the native kernel runs on the CPU, got positions on {uav_xy.device}")
    B, N, T, _ = uav_xy.shape
    if not 1 <= N <= MAX_UAVS:
        raise ValueError(f"the native kernel handles 1 to {MAX_UAVS} UAVs, got {N}")
    if T < 1:
        raise ValueError("the native kernel needs at least one time sample, got T=0")
    check_levels(levels)
    lib = library()
    stop.phase("kernel")
    xy = uav_xy.detach().to(torch.float64).contiguous()
    pts = points.detach().to("cpu", torch.float64).contiguous()
    P = pts.shape[0]
    threads = kernel_threads(B * P * N * T, threads, default_threads())
    if sinr is None:
        sizes, offset, per_design, tab = block_table(xy, levels, radius_sq, threads)
    else:  # the SINR rule's own table: the boxes of the samples, in float
        near = pts[(pts.abs() <= 1e11).all(1)].abs()  # the points the bounds serve (beyond 1e11 m: none)
        reach = (float(near[:, 0].max()), float(near[:, 1].max())) if near.numel() else (0.0, 0.0)
        tab, offset, kpad = sinr_table(xy, levels, threads, reach)
        sizes, per_design = torch.tensor(levels, dtype=torch.int64), tab.shape[1]
    tile_start = torch.empty(P + 1, dtype=torch.int64)
    if sinr is None:
        n_tiles = lib.uavrl_tiles(
            pts.data_ptr(), P, MAX_TILE, TILE_RADIUS * float(radius_sq) ** 0.5, tile_start.data_ptr()
        )
        rule, channel = None, None
    else:  # per point: the SINR rule has no tiles
        if len(sinr.channels) != N:
            raise ValueError(f"sinr.channels has {len(sinr.channels)} labels for {N} UAVs")
        n_tiles = P
        rule = torch.tensor([sinr.gamma0, sinr.h2, sinr.gamma, *reach], dtype=torch.float64)
        channel = torch.tensor(sinr.channels, dtype=torch.int64)
        if sinr.mates is not None and tuple(sinr.mates.shape) != (B, T, N):
            raise ValueError(f"sinr.mates has shape {tuple(sinr.mates.shape)}, want (B, T, N) = {(B, T, N)}")
    count = torch.empty(B, P, dtype=torch.int32)
    longest = torch.empty(B, P, dtype=torch.int32)
    total = B * n_tiles
    if total == 0:
        return count, longest
    # The kernel's own threads take GRAIN_TILES tiles (GRAIN_POINTS points) at a time: points near
    # the coverage edge cost more, so equal slices of the grid would leave a thread idle.
    work = torch.zeros(3, dtype=torch.int64)
    mates = bmates = boff = None
    if sinr is None:
        kpad = None
    if sinr is not None and sinr.mates is not None:
        mates = sinr.mates.to("cpu", torch.int64).contiguous()
        bmates, boff = mate_table(mates, levels, kpad)
    code = _call(
        lambda: lib.uavrl_outage_stats_threads(
            xy.data_ptr(),
            tab.data_ptr(),
            per_design,
            sizes.data_ptr(),
            offset.data_ptr(),
            len(levels),
            pts.data_ptr(),
            tile_start.data_ptr(),
            n_tiles,
            N,
            T,
            float(radius_sq),
            int(wrap),
            total,
            GRAIN_TILES if sinr is None else GRAIN_POINTS,
            threads,
            None if rule is None else rule.data_ptr(),
            None if channel is None else channel.data_ptr(),
            None if mates is None else mates.data_ptr(),
            None if bmates is None else bmates.data_ptr(),
            None if boff is None else boff.data_ptr(),
            None if kpad is None else kpad.data_ptr(),
            count.data_ptr(),
            longest.data_ptr(),
            work.data_ptr(),
        ),
        B * P * N * T,
    )
    if code == STOPPED:
        _raise_stopped("uavrl_outage_stats")
    if code:
        raise RuntimeError(f"uavrl_outage_stats failed (code {code})")
    w = work.tolist()
    LAST_WORK.update(bound_tests=w[0], tile_tests=w[1], sample_tests=w[2], tiles=int(n_tiles), threads=threads)
    return count, longest
