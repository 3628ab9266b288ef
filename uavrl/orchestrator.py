"""The orchestrator of ``uavrl.compare`` and ``uavrl.reproduce``: a list of :class:`Phase`, each one
Hydra multirun of an entry point (the command a user could type), validated all together before the
first job runs, then run in order.

Validation runs in this process through :func:`uavrl.app.validate_sweep` and returns the first
error as a value (:class:`PhaseError`), never scraped from a child's stderr. Running starts each
phase as its own process (its own Hydra) in its own session: a Ctrl-C reaches the orchestrator only,
which passes it on as SIGTERM (a phase still starting ends quietly; a running one stops at its safe
point and stays resumable) and waits for it. Jobs run with ``resume=auto``: a finished job is
skipped, an unfinished one resumed, so running the same phases again recomputes only what is missing.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
from dataclasses import dataclass

from uavrl import interrupt
from uavrl.errors import ConfigError
from uavrl.resources import Limits


@dataclass(frozen=True)
class Phase:
    """One multirun: its name, the entry point (``uavrl.<entry>``; its module's ``ENTRY``), the
    overrides, and what it produces (the line printed when it starts)."""

    name: str
    entry: str
    overrides: tuple[str, ...]
    what: str = ""
    sources: tuple[str, ...] = ()
    """The list settings of the orchestrating program whose overrides lead ``overrides``, in order
    (``reproduce.physics``, ...): where a job's refusal suggests a key, the one that sets it."""

    def argv(self, launcher: list[str]) -> list[str]:
        return ["-m", *self.overrides, *launcher]

    def command(self) -> str:
        """The phase as a command line (what reports print)."""
        return " ".join(["python -m uavrl." + self.entry, "-m", *(_quote(o) for o in self.overrides)])


@dataclass(frozen=True)
class PhaseError:
    """Why a phase cannot run: the phase's name and the one-line error of its entry point (and the
    overrides of the fix it suggests, :attr:`uavrl.errors.ConfigError.fixes`)."""

    phase: str
    message: str
    fixes: tuple[tuple[str, str], ...] = ()

    def __str__(self) -> str:
        return f"phase {self.phase}: {self.message}" if self.phase else self.message


def _quote(o: str) -> str:
    return f"'{o}'" if any(c in o for c in "${}[] ") else o


def entry_of(phase: Phase):  # -> uavrl.app.Entry
    """The entry point a phase runs (the ``ENTRY`` of ``uavrl.<phase.entry>``)."""
    return importlib.import_module(f"uavrl.{phase.entry}").ENTRY


@dataclass(frozen=True)
class Validated:
    """What :func:`validate` found: the number of jobs, a lower bound on their computing together
    (s; :func:`uavrl.resources.check_total_time`), and the first error (None when all are valid)."""

    jobs: int
    seconds: float
    error: PhaseError | None


def validate(phases: list[Phase], launcher: list[str], limits: Limits | None = None,
             what: str = "the jobs") -> Validated:
    """Check every job of every phase (configs, limits, resume=auto folders, launcher settings)
    and, with ``limits``, all of them together against ``limits.hours`` (each job is checked alone
    by its entry point; ``what`` names them in the refusal), with this machine's per-evaluation
    cost in the bound (:func:`uavrl.resources.evaluation_overhead_s`). Writes nothing."""
    from uavrl.app import validate_sweep
    from uavrl.resources import check_total_time, time_ledger

    total = 0
    with time_ledger() as ledger:
        for phase in phases:
            try:
                total += validate_sweep(entry_of(phase), phase.argv(launcher))
            except ConfigError as e:
                return Validated(total, ledger.pair_seconds, PhaseError(phase.name, str(e), e.fixes))
    if limits is None:
        return Validated(total, ledger.pair_seconds, None)
    try:
        seconds = check_total_time(ledger, limits, what, "split the work into smaller runs or raise limits.hours",
                                   calibrate=True)
    except ConfigError as e:
        return Validated(total, ledger.pair_seconds, PhaseError("", str(e)))
    return Validated(total, seconds, None)


def run(phase: Phase, launcher: list[str], say: str = "") -> int:
    """Run one phase as its own process; returns its exit status (``say``: the program name that
    prints the phase's ``what`` as it starts)."""
    if say and phase.what:
        print(f"{say}: {phase.name}: {phase.what}", file=sys.stderr, flush=True)
    proc = subprocess.Popen([sys.executable, "-m", f"uavrl.{phase.entry}", *phase.argv(launcher)],
                            start_new_session=True)
    try:
        proc.wait()
    except interrupt.Interrupted:
        if proc.poll() is None:
            proc.terminate()
        proc.wait()
        raise
    return proc.returncode


def run_here(phase: Phase, launcher: list[str]) -> int:
    """Run one phase in this process (the comparison's jobs, whose entry is this program's own);
    returns its exit status (128 + the signal's number when interrupted)."""
    from uavrl.app import main

    return main(entry_of(phase), phase.argv(launcher))


def check_own_sweeps(prog: str, argv: list[str], preset: str, lists: str) -> None:
    """Refuse, for a program that runs its own sweeps (``prog``: ``uavrl.compare``, ``uavrl.plan``),
    ``-m``, a ``resume=`` other than ``auto`` and a sweep override (``lists``: what the user sets
    instead); ConfigError (one line)."""
    from uavrl.app import MULTIRUN_FLAGS
    from uavrl.config import is_sweep_override

    if any(a in MULTIRUN_FLAGS for a in argv):
        raise ConfigError(f"{prog} runs its own sweeps: leave out -m (pick the preset with {preset}=...)")
    again = [a for a in argv if a.startswith("resume=") and a != "resume=auto"]
    if again:
        raise ConfigError(f"{again[0]}: {prog} continues its own jobs (resume=auto): run the same {prog} command "
                          "again, without resume=")
    swept = [a for a in argv if not a.startswith("-") and is_sweep_override(a)]
    if swept:
        raise ConfigError(f"{swept[0]}: {prog} sweeps {lists} itself; set those lists instead")


def split_flags(argv: list[str]) -> tuple[list[str], list[str], bool]:
    """A program's command line as (its overrides, the launcher's overrides ``hydra/launcher=`` and
    ``hydra.launcher.*``, passed to every phase; whether ``--validate-only`` was given)."""
    validate_only = "--validate-only" in argv
    launcher = [a for a in argv if a.startswith(("hydra/launcher=", "hydra.launcher."))]
    return [a for a in argv if a != "--validate-only" and a not in launcher], launcher, validate_only
