"""A process-wide request to stop that the long computations of the physics poll between chunks.

:mod:`uavrl.core.interrupt` turns SIGINT / SIGTERM into :func:`request` (from its signal handler, in the
main thread; not inside a loop that finishes its step first, a training's); every pass that can run for long checks :func:`check` between its chunks and leaves
by raising :class:`Interrupted`: the chunked passes of the energy (:func:`uavrl.physics.curves.base.sampled_mean`),
the positions and the torch backend of the coverage maps (:mod:`uavrl.physics.coverage`,
:mod:`uavrl.physics.interference`) and the flight envelope (:mod:`uavrl.physics.flight`), also
on a helper thread. The C kernel (:mod:`uavrl.physics.native`) cannot run Python while it runs, so
a hook (:func:`on_change`) sets its own flag, which it reads once per block of time samples; it
returns early and its wrapper calls :func:`check`. A computation cut short this way leaves nothing
half-done behind it: its caller only writes what a finished pass returns.
"""

from __future__ import annotations

import os
from collections.abc import Callable


class Interrupted(BaseException):
    """The run was asked to stop by a signal (``signum``). A BaseException, like KeyboardInterrupt,
    so that no ``except Exception`` (ours, Hydra's, a library's) swallows it."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"interrupted by signal {signum}")
        self.signum = signum


_state: dict[str, int | None] = {"signum": None}
_hooks: list[Callable[[bool], None]] = []


def request(signum: int) -> None:
    """Ask every long computation to stop (``signum``: the signal that asked; the first one is kept)."""
    if _state["signum"] is None:
        _state["signum"] = signum
    for hook in list(_hooks):
        hook(True)


def clear() -> None:
    """Forget a request (a new run in this process starts un-stopped)."""
    _state["signum"] = None
    for hook in list(_hooks):
        hook(False)


def requested() -> int | None:
    """The signal that asked the process to stop, or None (any thread may read it)."""
    return _state["signum"]


def check() -> None:
    """A poll point between two chunks of a long computation: raise :class:`Interrupted` if a stop
    was requested. One dict lookup: cheap enough for any loop whose body is a torch pass."""
    signum = _state["signum"]
    if signum is not None:
        raise Interrupted(signum)


def phase(name: str) -> None:
    """Mark the start of a long pass (a debugging hook, as :func:`uavrl.core.interrupt.pause_point`): if
    ``$UAVRL_PHASE_FILE`` is set, append ``name`` and a newline to that file, so that a test can send
    its signal while the pass runs. Names: ``energy``, ``positions``, ``kernel``, ``torch coverage``,
    ``flight`` (``energy``, ``positions`` and ``flight`` where the pass takes more than one chunk;
    ``kernel`` and ``torch coverage`` at every coverage-map call)."""
    marker = os.environ.get("UAVRL_PHASE_FILE")
    if marker:
        with open(marker, "a") as fh:
            fh.write(f"{name}\n")


def on_change(hook: Callable[[bool], None]) -> None:
    """Call ``hook(True)`` on every :func:`request` and ``hook(False)`` on every :func:`clear`
    (at once with True when a stop is already requested): how a flag outside Python follows."""
    _hooks.append(hook)
    if _state["signum"] is not None:
        hook(True)
