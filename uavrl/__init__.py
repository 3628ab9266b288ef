"""uavrl: UAV path planning for coverage-hole avoidance at least propulsion energy."""

import sys as _sys

__version__ = "0.1.0"


def _quiet_start() -> None:
    """Started as ``python -m uavrl.<entry>`` (``sys.argv[0]`` is ``-m`` while the package is
    imported): a SIGINT / SIGTERM before the entry point installs its own handlers
    (:func:`uavrl.core.interrupt.install`) ends the process with one line and 128 + the signal's number,
    not a traceback from inside an import. Nothing has been written at that point. Importing uavrl
    as a library leaves the signal handlers alone."""
    import os
    import signal

    orig = getattr(_sys, "orig_argv", [])
    prog = orig[orig.index("-m") + 1] if "-m" in orig[:-1] else "uavrl"

    def handler(signum: int, frame: object) -> None:
        os.write(2, f"{prog}: interrupted by signal {signum} while starting; nothing was written\n".encode())
        os._exit(128 + signum)

    for s in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(s) is not signal.SIG_IGN:  # a signal the parent chose to ignore stays ignored
            signal.signal(s, handler)


if _sys.argv[:1] == ["-m"]:
    _quiet_start()
