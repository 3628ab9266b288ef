"""SIGINT / SIGTERM as a Python exception, or as a flag inside loops that stop at a safe point.

:func:`install` makes both signals raise :class:`Interrupted` wherever the program is, so that
``finally`` blocks clean up (a run folder being created disappears). Inside :func:`deferred` they
only set a flag: a loop that checkpoints polls :func:`requested` and leaves at its next safe point.
Outside such a block, and inside one opened with ``abandon=True`` (a loop whose step writes nothing
before it is finished: an evaluation's batch), the signal also asks every long computation of the
physics to stop (:mod:`uavrl.core.stop`): the C kernel and the chunked positions, torch coverage, energy
and flight-envelope passes raise :class:`Interrupted` at their next chunk (a fraction of a second),
so the step in progress is abandoned and the loop's last safe point is what stays (an evaluation
row is written only after its maps). A training's step is finished and checkpointed instead.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

from uavrl.core import stop
from uavrl.core.stop import Interrupted

__all__ = ["Interrupted", "deferred", "install", "pause_point", "requested"]

_state: dict = {"depth": 0, "signum": None, "abandon": []}


def _handler(signum: int, frame: object) -> None:
    if _state["depth"] == 0 or _state["abandon"][-1]:
        stop.request(signum)  # the long computations (and the C kernel's flag) stop at their next chunk
    if _state["depth"] > 0:
        _state["signum"] = signum
        return
    raise Interrupted(signum)


def install() -> None:
    """Route SIGINT and SIGTERM through this module (main thread only); a stop requested before
    (by an earlier run in this process) is forgotten."""
    stop.clear()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _handler)


def requested() -> int | None:
    """The signal received inside :func:`deferred`, if any."""
    return _state["signum"]


@contextmanager
def deferred(abandon: bool = False) -> Iterator[None]:
    """Within the block a signal only sets :func:`requested`; a signal still pending when the block
    ends is raised then. ``abandon``: the signal also stops the computation in progress
    (:func:`uavrl.core.stop.request`), which raises :class:`Interrupted` out of the block at its next
    chunk: for a loop whose step may be dropped whole (it writes nothing until it is done)."""
    _state["depth"] += 1
    _state["abandon"].append(abandon)
    signum = None
    try:
        yield
    finally:
        _state["depth"] -= 1
        _state["abandon"].pop()
        if _state["depth"] == 0:  # also when a computation inside raised Interrupted itself
            signum, _state["signum"] = _state["signum"], None
    if signum is not None:
        raise Interrupted(signum)


def pause_point(name: str) -> None:
    """A place where a fault-injection test can stop the process (a debugging hook).

    If ``$UAVRL_PAUSE_AT`` names this point, write ``$UAVRL_PAUSE_FILE`` (when set) and sleep until
    a signal arrives, so a test can send SIGINT or SIGKILL at exactly this moment. Points: after
    validation (``validated``; of every job of a sweep: ``sweep-validated``; of every phase of a
    comparison or a reproduction, before its jobs run: ``study-validated``), right after the run folder is created
    (``created``), after each streamed batch (``batch``), after each training iteration (``iteration``)."""
    import os
    import time

    if os.environ.get("UAVRL_PAUSE_AT") != name:
        return
    marker = os.environ.get("UAVRL_PAUSE_FILE")
    if marker:
        with open(marker, "w") as fh:
            fh.write(f"{os.getpid()} {name}\n")
    while True:
        time.sleep(0.05)
        if _state["depth"] > 0 and _state["signum"] is not None:
            return
