"""The hot path's memory policy: freed buffers stay in the process's heap instead of going back to
the kernel, so the next evaluation's tensors reuse them without page faults.

Why: one evaluation at (grid 101, dt 0.1 s, batch 1) makes some 30 temporary tensors of 0.4-0.8 MB
(positions of 5 UAVs x 10 000 samples). glibc's malloc serves blocks of that size from fresh
``mmap`` pages and returns them on ``free`` (or trims the top of the heap), so every evaluation
touches all its pages afresh: on a virtual machine each page fault costs about a microsecond and
together they were a quarter of an evaluation (docs/performance.md). PyTorch's CPU tuning guide
recommends a caching allocator (jemalloc, tcmalloc) for the same reason; this sets glibc's own
knobs (``mallopt``) instead, which needs nothing installed:

* ``M_MMAP_THRESHOLD`` = :data:`MMAP_THRESHOLD_BYTES`: blocks below it come from the heap;
* ``M_TRIM_THRESHOLD`` = :data:`TRIM_THRESHOLD_BYTES`: up to that much free heap is kept.

The price is resident memory: at most :data:`TRIM_THRESHOLD_BYTES` of freed heap stays mapped.
Applied once per process on the first evaluation (:func:`keep_freed_memory`); a no-op where the C
library is not glibc, and ``UAVRL_MALLOC=default`` leaves malloc as it is.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
from functools import cache

MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
"""Blocks from this size up (bytes) are still mapped one by one: glibc's own ceiling for its dynamic
threshold on 64-bit (``DEFAULT_MMAP_THRESHOLD_MAX``), reached only by the positions of a large batch
(64 designs at the report resolution: 51 MB), whose page faults are small beside its work."""

TRIM_THRESHOLD_BYTES = 256 * 1024 * 1024
"""Free memory at the top of the heap kept for reuse (bytes)."""

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's malloc.h


@cache
def keep_freed_memory() -> bool:
    """Set glibc's malloc to keep freed buffers (see the module docstring), once per process.

    Returns whether the policy is in effect (False: ``UAVRL_MALLOC=default``, or a C library
    without ``mallopt``)."""
    if os.environ.get("UAVRL_MALLOC", "").strip().lower() == "default":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    ok = mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1
    return mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) == 1 and ok
