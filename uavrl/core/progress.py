"""The progress bars of every long loop: tqdm's on a terminal, plain lines in a log.

On a terminal (stderr a tty) :func:`progress_bar` is tqdm's bar, redrawn in place, nested bars each
in a row of their own. Redirected to a file or a pipe (a log, a batch job, CI, a test), tqdm's redraws
would leave carriage returns and, for nested bars, cursor-up escapes (``ESC[A``) in the file; there
the bar is a :class:`LogBar`: the same counts, rate and time left, as one plain line when it starts,
at most one every :data:`LOG_EVERY_S` seconds while it runs, and one when it ends (its final count).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable
from typing import Any

from tqdm import tqdm

LOG_EVERY_S = 30.0
"""Seconds between two lines of a bar written to a log (not a terminal)."""

LOG_FORMAT = "{desc}: {percentage:3.0f}% {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_fmt}{postfix}]"
"""A log line: the bar's name, percentage, count of its total, time spent and left, rate (no drawn bar)."""


class LogBar(tqdm):
    """tqdm for a stream that is not a terminal: each display a whole line ending in a newline,
    never a carriage return nor a cursor movement; at most one line per :data:`LOG_EVERY_S` seconds
    (an explicit ``refresh`` too) and the final count once at :meth:`close`."""

    def __init__(self, *args: Any, **kw: Any) -> None:
        self._shown: tuple[Any, ...] | None = None  # (n, total, postfix) of the last line written
        self._shown_t = 0.0
        kw.setdefault("mininterval", LOG_EVERY_S)
        kw.setdefault("maxinterval", LOG_EVERY_S)
        kw.setdefault("bar_format", LOG_FORMAT)
        kw["dynamic_ncols"] = False
        super().__init__(*args, **kw)

    def display(self, msg: str | None = None, pos: int | None = None) -> bool:
        if msg == "":  # tqdm clearing its row: nothing to take back in a log
            return False
        self.fp.write((self.__str__() if msg is None else msg) + "\n")
        getattr(self.fp, "flush", lambda: None)()
        self._shown, self._shown_t = self._state(), time.monotonic()
        return True

    def _state(self) -> tuple[Any, ...]:
        return self.n, self.total, self.postfix

    def clear(self, nolock: bool = False) -> None:
        """Nothing to clear: a log keeps its lines."""

    def refresh(self, nolock: bool = False, lock_args: Any = None) -> bool:
        if self._shown is not None and time.monotonic() - self._shown_t < self.mininterval:
            return False
        return bool(super().refresh(nolock=nolock, lock_args=lock_args))

    def close(self) -> None:
        if not self.disable and self._shown != self._state():
            self.display()  # the final count (and postfix), once
        self.leave = False  # tqdm's own closing redraw would repeat it (or clear a row a log does not have)
        super().close()


def is_terminal(stream: Any) -> bool:
    """Whether ``stream`` is an interactive terminal (a file, a pipe or an in-memory buffer is not)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def progress_bar(iterable: Iterable[Any] | None = None, **kw: Any) -> tqdm:
    """A progress bar on stderr (tqdm's keywords: ``total``, ``desc``, ``unit``, ``initial``, ``leave``,
    ``disable``): tqdm's on a terminal, a :class:`LogBar` otherwise."""
    stream = sys.stderr
    cls = tqdm if is_terminal(stream) else LogBar
    return cls(iterable, file=stream, **kw)
