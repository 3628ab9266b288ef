"""The orchestrator of ``uavrl.compare`` and ``uavrl.reproduce``: a list of :class:`Phase`, each one
Hydra multirun of an entry point (the command a user could type), validated all together before the
first job runs, then run in order.

Validation runs in this process through :func:`uavrl.shell.app.validate_sweep` and returns the first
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
from collections.abc import Iterator
from typing import Any

from uavrl.core import interrupt
from uavrl.core.errors import ConfigError
from uavrl.shell.resources import Limits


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
    overrides of the fix it suggests, :attr:`uavrl.core.errors.ConfigError.fixes`)."""

    phase: str
    message: str
    fixes: tuple[tuple[str, str], ...] = ()

    def __str__(self) -> str:
        return f"phase {self.phase}: {self.message}" if self.phase else self.message


def _quote(o: str) -> str:
    return f"'{o}'" if any(c in o for c in "${}[] ") else o


def entry_of(phase: Phase):  # -> uavrl.shell.app.Entry
    """The entry point a phase runs (the ``ENTRY`` of ``uavrl.<phase.entry>``)."""
    return importlib.import_module(f"uavrl.{phase.entry}").ENTRY


@dataclass(frozen=True)
class Validated:
    """What :func:`validate` found: the number of jobs, a lower bound on their computing together
    (s; of the work certain to be made: :func:`uavrl.shell.resources.check_total_time`), and the first error (None when all are valid);
    ``expected``: each job's expected seconds at this machine's measured rates, in run order
    (:mod:`uavrl.shell.estimates`; empty when not asked for or on an error)."""

    jobs: int
    seconds: float
    error: PhaseError | None
    expected: tuple[float, ...] = ()
    per_phase: tuple[int, ...] = ()
    """Jobs of each phase, in order."""

    @property
    def estimate_s(self) -> float:
        """The expected seconds of every job together (0 when not estimated)."""
        return float(sum(self.expected))


def validate(
    phases: list[Phase],
    launcher: list[str],
    limits: Limits | None = None,
    what: str = "the jobs",
    estimate: bool = False,
    here: bool = False,
    prog: str = "",
) -> Validated:
    """Check every job of every phase (configs, limits, resume=auto folders, launcher settings)
    and, with ``limits``, all of them together against ``limits.hours`` (each job is checked alone
    by its entry point; ``what`` names them in the refusal), with this machine's per-evaluation
    cost in the bound (:func:`uavrl.shell.resources.evaluation_overhead_s`). With ``estimate``, each job's
    expected time (``here``: the phases run in this process, :func:`run_here`; else each as its own
    process, :func:`run`, which starts Python again); ``prog`` set: on a terminal, a line says the
    validation is under way until it ends (:func:`uavrl.shell.estimates.transient_line`). Writes nothing."""
    import time

    from uavrl.shell.app import validate_sweep
    from uavrl.shell.estimates import transient_line
    from uavrl.shell.resources import check_total_time, time_ledger

    total, counts, seen = 0, [], set()
    checking = (
        (f"{prog}: checking {what} of {len(phases)} phase(s) before the first runs (configs, limits, run folders)")
        if prog
        else ""
    )
    with time_ledger() as ledger, transient_line(checking):
        for phase in phases:
            first, t0 = len(ledger.jobs), time.perf_counter()
            try:
                counts.append(validate_sweep(entry_of(phase), phase.argv(launcher)))
                total += counts[-1]
            except ConfigError as e:
                return Validated(total, ledger.sure_pair_seconds, PhaseError(phase.name, str(e), e.fixes))
            if estimate and first < len(ledger.jobs):  # the phase checks its sweep again before its first job
                ledger.jobs[first].fixed_s += time.perf_counter() - t0 + _process_s(ledger.jobs[first:], here, seen)
    expected = _expected(ledger) if estimate else ()
    if limits is None:
        return Validated(total, ledger.sure_pair_seconds, None, expected, tuple(counts))
    try:
        seconds = check_total_time(
            ledger, limits, what, "split the work into smaller runs or raise limits.hours", calibrate=True
        )
    except ConfigError as e:
        return Validated(total, ledger.sure_pair_seconds, PhaseError("", str(e)))
    return Validated(total, seconds, None, expected, tuple(counts))


def announced(phases: list[Phase], v: Validated, prog: str, lines: bool = True) -> Iterator[Phase]:
    """The phases in turn, each with the whole study's progress announced to its jobs (they print
    "job k of n" and the time left, :func:`uavrl.shell.estimates.job_starting`; ``lines=False``: the study
    shows its own bar and the jobs print none); cleared at the end."""
    import time

    from uavrl.shell.estimates import clear_progress, set_progress

    started, done = time.time(), 0
    try:
        for phase, n in zip(phases, v.per_phase):
            if v.expected:
                set_progress(prog, v.expected, started, done, lines)
            yield phase
            done += n
    finally:
        clear_progress()


def _process_s(jobs: list[Any], here: bool, seen: set[str]) -> float:
    """What a phase run as its own process pays to start and to import the libraries its ``jobs``
    need (s); for a phase run in this process (``here``) only the libraries this process has not
    imported yet and ``seen`` (updated) does not hold: later phases find them loaded."""
    from uavrl.shell.estimates import imports_seconds, process_rates

    if here:
        return imports_seconds(jobs, seen=seen)
    return process_rates().startup_s + imports_seconds(jobs, fresh=True)


def _expected(ledger: Any) -> tuple[float, ...]:
    from uavrl.shell.estimates import job_seconds

    return tuple(job_seconds(job) for job in ledger.jobs)


def run(phase: Phase, launcher: list[str], say: str = "") -> int:
    """Run one phase as its own process; returns its exit status (``say``: the program name that
    prints the phase's ``what`` as it starts)."""
    if say and phase.what:
        print(f"{say}: {phase.name}: {phase.what}", file=sys.stderr, flush=True)
    proc = subprocess.Popen(
        [sys.executable, "-m", f"uavrl.{phase.entry}", *phase.argv(launcher)], start_new_session=True
    )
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
    from uavrl.shell.app import main

    return main(entry_of(phase), phase.argv(launcher))


def check_own_sweeps(prog: str, argv: list[str], preset: str, lists: str) -> None:
    """Refuse, for a program that runs its own sweeps (``prog``: ``uavrl.compare``, ``uavrl.plan``),
    ``-m``, a ``resume=`` other than ``auto`` and a sweep override (``lists``: what the user sets
    instead); ConfigError (one line)."""
    from uavrl.shell.app import MULTIRUN_FLAGS
    from uavrl.configuration.config import is_sweep_override

    if any(a in MULTIRUN_FLAGS for a in argv):
        raise ConfigError(f"{prog} runs its own sweeps: leave out -m (pick the preset with {preset}=...)")
    again = [a for a in argv if a.startswith("resume=") and a != "resume=auto"]
    if again:
        raise ConfigError(
            f"{again[0]}: {prog} continues its own jobs (resume=auto): run the same {prog} command "
            "again, without resume="
        )
    swept = [a for a in argv if not a.startswith("-") and is_sweep_override(a)]
    if swept:
        raise ConfigError(f"{swept[0]}: {prog} sweeps {lists} itself; set those lists instead")


def split_flags(argv: list[str]) -> tuple[list[str], list[str], bool]:
    """A program's command line as (its overrides, the launcher's overrides ``hydra/launcher=`` and
    ``hydra.launcher.*``, passed to every phase; whether ``--validate-only`` was given)."""
    validate_only = "--validate-only" in argv
    launcher = [a for a in argv if a.startswith(("hydra/launcher=", "hydra.launcher."))]
    return [a for a in argv if a != "--validate-only" and a not in launcher], launcher, validate_only
