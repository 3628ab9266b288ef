"""SIGINT / SIGTERM as a Python exception, or as a flag inside loops that stop at a safe point.

:func:`install` makes both signals raise :class:`Interrupted` wherever the program is, so that
``finally`` blocks clean up (a run folder being created disappears). Inside :func:`deferred` they
only set a flag: a loop that checkpoints polls :func:`requested` and leaves at its next safe point.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager


class Interrupted(BaseException):
    """The run was asked to stop by a signal (``signum``). A BaseException, like KeyboardInterrupt,
    so that no ``except Exception`` (ours, Hydra's, a library's) swallows it."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"interrupted by signal {signum}")
        self.signum = signum


_state = {"depth": 0, "signum": None}


def _handler(signum: int, frame: object) -> None:
    if _state["depth"] > 0:
        _state["signum"] = signum
        return
    raise Interrupted(signum)


def install() -> None:
    """Route SIGINT and SIGTERM through this module (main thread only)."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _handler)


def requested() -> int | None:
    """The signal received inside :func:`deferred`, if any."""
    return _state["signum"]


@contextmanager
def deferred() -> Iterator[None]:
    """Within the block a signal only sets :func:`requested`; a signal still pending when the block
    ends is raised then."""
    _state["depth"] += 1
    try:
        yield
    finally:
        _state["depth"] -= 1
    if _state["depth"] == 0 and _state["signum"] is not None:
        signum, _state["signum"] = _state["signum"], None
        raise Interrupted(signum)


def pause_point(name: str) -> None:
    """A place where a fault-injection test can stop the process (a debugging hook).

    If ``$UAVRL_PAUSE_AT`` names this point, write ``$UAVRL_PAUSE_FILE`` (when set) and sleep until
    a signal arrives, so a test can send SIGINT or SIGKILL at exactly this moment. Points: after
    validation (``validated``; of every job of a sweep: ``sweep-validated``), right after the run folder is created (``created``), after each
    streamed batch (``batch``), after each training iteration (``iteration``)."""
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
