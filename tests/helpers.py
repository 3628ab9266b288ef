"""What the tests share: running an entry point (in this process, or ``python -m uavrl.<entry>`` as a
process of its own, interrupted or paused), the refusal every entry point makes (exit 2, one stderr
line, no traceback), strict JSON, a folder's files, and tiny run settings.

Imported as ``from helpers import ...``: ``tests/`` is not a package, and pytest puts the folder of
its conftest.py on ``sys.path``, so one file or the whole suite (``-n 2`` too) imports it the same way.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import IO

QUIET = {"WANDB_MODE": "disabled", "PYTHONUNBUFFERED": "1"}
"""What an entry point's own process gets on top of the environment: no wandb, unbuffered output."""
ENV = {**os.environ, **QUIET}
"""The environment as this process started, with :data:`QUIET`."""
EVAL = ["coverage.grid_n=11", "coverage.dt=10"]
TRAIN_QUICK = [
    "train=quick",
    "train.total_frames=128",
    "train.init_random_frames=64",
    "env.grid_n=11",
    "env.dt=10",
    "env.n_steps=3",
    "coverage.grid_n=15",
    "coverage.dt=5",
    "agent.batch_size=32",
]
"""The quick training of two batches the training-run tests share (each adds its logger and figures)."""
TRAIN_LOOP = [
    "env.grid_n=11",
    "env.dt=10",
    "coverage.grid_n=11",
    "coverage.dt=10",
    "env.batch_size=16",
    "env.n_steps=3",
    "train.total_frames=128",
    "train.frames_per_batch=64",
    "train.init_random_frames=64",
    "agent.batch_size=32",
]
"""The smallest training loop of two batches of 64 frames (the loop and learning-figure tests)."""
TRAIN = [
    "problem=P1",
    "train=quick",
    "train.total_frames=128",
    "train.init_random_frames=64",
    "env.grid_n=11",
    "env.dt=10",
    "env.n_steps=3",
    "coverage.grid_n=11",
    "coverage.dt=10",
    "agent.batch_size=32",
    "logger=csv",
]


SEPARATE = os.environ.get("UAVRL_TEST_SEPARATE") == "1"
"""Run every :func:`uavrl` call as its own process (``UAVRL_TEST_SEPARATE=1``), as a user would."""


def uavrl(
    entry: str, *args: str, cwd: Path, env: dict | None = None, timeout: float = 300, separate: bool = False
) -> subprocess.CompletedProcess:
    """``python -m uavrl.<entry> args`` in ``cwd``: its exit status, stdout and stderr. In this
    process (``main(argv)``, no interpreter start-up) unless ``separate``, ``env`` or
    ``UAVRL_TEST_SEPARATE=1`` asks for a process of its own (signals, plugins, start-up itself)."""
    if separate or env or SEPARATE:
        return entry_process(entry, *args, cwd=cwd, timeout=timeout, env={**ENV, **(env or {})})
    return run_here(entry, list(args), cwd)


def entry_process(
    entry: str,
    *args: str,
    cwd: Path | None = None,
    env: Mapping[str, str] | None = None,
    timeout: float | None = 300,
    stderr: int | IO[str] = subprocess.PIPE,
) -> subprocess.CompletedProcess:
    """``python -m uavrl.<entry> args`` as a process of its own, run to its end: its exit status,
    stdout and stderr (text). ``cwd``: its working directory (this one if None); ``env``: its whole
    environment (if None, this process's as it is now, a test's ``monkeypatch.setenv`` included, with
    :data:`QUIET`); ``timeout``: seconds, None for none; ``stderr``: where its stderr goes (captured
    unless a file is given: a log rather than a terminal)."""
    env = {**os.environ, **QUIET} if env is None else dict(env)
    return subprocess.run(
        [sys.executable, "-m", f"uavrl.{entry}", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=stderr,
        text=True,
        timeout=timeout,
        env=env,
    )


def interrupted(entry: str, args: list[str], csv: Path, rows: int = 3, wait_s: float = 240) -> tuple[int, str]:
    """``python -m uavrl.<entry> args`` as a process of its own, sent SIGINT once the metrics file ``csv``
    holds ``rows`` lines (or after ``wait_s``): its exit status and stderr."""
    proc = subprocess.Popen(
        [sys.executable, "-m", f"uavrl.{entry}", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    deadline = time.time() + wait_s
    while time.time() < deadline and (not csv.is_file() or len(csv.read_text().split()) < rows):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def run_here(entry: str, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """An entry point's ``main(args)`` in this process with ``cwd`` as the working directory, its
    stdout and stderr captured; the signal handlers, environment, ``sys.argv``, working directory
    and torch's thread count it may change are put back afterwards."""
    import contextlib
    import importlib
    import io

    import torch

    out, err = io.StringIO(), io.StringIO()
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    environ, argv, here, threads = dict(os.environ), sys.argv, os.getcwd(), torch.get_num_threads()
    module = importlib.import_module(f"uavrl.{entry}")
    if not hasattr(module, "main"):  # a package whose command is its __main__ (reproduce, amortize)
        module = importlib.import_module(f"uavrl.{entry}.__main__")
    try:
        os.environ["WANDB_MODE"] = "disabled"
        os.chdir(cwd)
        sys.argv = [f"uavrl.{entry}", *args]
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = module.main(list(args))
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        os.chdir(here)
        sys.argv = argv
        os.environ.clear()
        os.environ.update(environ)
        torch.set_num_threads(threads)
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    return subprocess.CompletedProcess([f"uavrl.{entry}", *args], code, out.getvalue(), err.getvalue())


def refused(p: subprocess.CompletedProcess | tuple[int, str], entry: str, needle: str = "") -> str:
    """Exit 2, exactly one stderr line ``uavrl.<entry>: error: ...`` holding ``needle``, no traceback;
    returns that line. ``p`` is a finished process, or an in-process run's (exit status, stderr)."""
    code, err = p if isinstance(p, tuple) else (p.returncode, p.stderr)
    lines = err.strip().splitlines()
    assert code == 2, (code, err[-3000:])
    assert len(lines) == 1 and "Traceback" not in err, err[-3000:]
    assert lines[0].startswith(f"uavrl.{entry}: error: ") and needle in lines[0], lines[0]
    return lines[0]


def strict(path: Path) -> object:
    """Parse JSON refusing NaN and Infinity (not JSON)."""

    def bad(x: str) -> None:
        raise ValueError(f"{path}: {x} is not JSON")

    return json.loads(path.read_text(), parse_constant=bad)


def files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")} if root.exists() else set()


def start(entry: str, *args: str, cwd: Path, pause: str, tmp: Path) -> tuple[subprocess.Popen, Path]:
    """Start an entry point that will stop at pause point ``pause``; returns it and its marker file."""
    marker = tmp / f"paused-{pause}-{time.monotonic_ns()}"
    proc = subprocess.Popen(
        [sys.executable, "-m", f"uavrl.{entry}", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**ENV, "UAVRL_PAUSE_AT": pause, "UAVRL_PAUSE_FILE": str(marker)},
    )
    deadline = time.time() + 240
    while not marker.exists():
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        assert time.time() < deadline, "the pause point was never reached"
        time.sleep(0.05)
    return proc, marker
