"""The reproduction's work, as Hydra multiruns of the project's entry points (one command each).

Every phase is the command a user could type; :func:`commands` lists them and the report names the
one behind each table and figure. Jobs go to ``<dir>/jobs/<phase>/<job>`` with ``resume=auto``:
a finished job is skipped, an unfinished one resumed, so re-running the reproduction recomputes only
what is missing. Launcher overrides (``hydra/launcher=joblib``, ``hydra.launcher.*``) given to
``uavrl.reproduce`` are passed to every phase.
"""

from __future__ import annotations

import csv
import io
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from uavrl import interrupt
from uavrl.paper import paper_rows
from uavrl.physics import CURVES
from uavrl.reproduce.settings import ReproduceSettings
from uavrl.runs import atomic_write


@dataclass
class Phase:
    """One multirun: the entry point, its overrides, and what it produces."""

    name: str
    entry: str
    overrides: tuple[str, ...]
    what: str
    error: str = ""  # why its validation failed

    def argv(self, launcher: list[str]) -> list[str]:
        return ["-m", *self.overrides, *launcher]

    def command(self) -> str:
        """The phase as a command line (what the report prints)."""
        return " ".join(["python -m uavrl." + self.entry, "-m", *(_quote(o) for o in self.overrides)])


def _quote(o: str) -> str:
    return f"'{o}'" if any(c in o for c in "${}[] ") else o


def paper_csv(curve: str) -> str:
    """The paper's designs of one family as a designs CSV (header: the family's parameters)."""
    names = CURVES[curve].param_names
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for r in paper_rows():
        if r.curve == curve:
            w.writerow([repr(r.design[n]) for n in names])
    return buf.getvalue()


def commands(s: ReproduceSettings) -> list[Phase]:
    """Every phase of the reproduction, in order."""
    jobs = Path(s.dir) / "jobs"
    phys, search = list(s.physics), list(s.search)
    auto = ["resume=auto"]
    problems = ",".join(s.problems)
    phases = [
        Phase("audit", "paper_check", (*phys, *auto, f"hydra.sweep.dir={jobs / 'audit'}", "hydra.sweep.subdir=all"),
              "the convention audit of every paper row"),
        Phase("paper", "evaluate", (*phys, *auto, "curve=spiral,oval", f"designs={Path(s.dir) / 'inputs'}/paper_${{curve.name}}.csv",
                                    "max_plots=8", f"hydra.sweep.dir={jobs / 'paper'}", "hydra.sweep.subdir=${curve.name}"),
              "the paper's designs at the report resolution (maps, paths)"),
        Phase("truth", "scan", (*phys, *search, *s.scan, *auto, f"problem={problems}", f"hydra.sweep.dir={jobs / 'truth'}",
                                "hydra.sweep.subdir=${problem.name}"),
              "the validated ground truth of each problem"),
        Phase("td3", "train", (*phys, *search, *s.train, *auto, f"problem={problems}", "logger=none",
                               f"hydra.sweep.dir={jobs / 'td3'}", "hydra.sweep.subdir=${problem.name}"),
              "TD3 on each problem"),
        Phase("front", "frontier", (*phys, *s.pareto, *auto, "curve=spiral,oval", "pareto.method=dense,nsga2",
                                    f"hydra.sweep.dir={jobs / 'front'}",
                                    "hydra.sweep.subdir=${curve.name}_${pareto.method}"),
              "the Pareto fronts of (worst T_max, average power): dense (exact) and NSGA-II"),
    ]
    for curve, caps in (("spiral", s.t_th_spiral), ("oval", s.t_th_oval)):
        if caps:
            phases.append(Phase(f"sweep_{curve}", "train",
                                (*phys, *search, *s.train, *auto, "problem=P4", f"curve={curve}",
                                 "problem.t_th=" + ",".join(f"{c:g}" for c in caps), "logger=none",
                                 f"hydra.sweep.dir={jobs / 'sweep'}", "hydra.sweep.subdir=${curve.name}_t${problem.t_th}"),
                                f"TD3 on P4 ({curve}) at each cap T_th of the trade-off"))
    return phases


def write_inputs(s: ReproduceSettings) -> list[Path]:
    """The designs files the ``paper`` phase evaluates (rewritten only when their content changes);
    returns the files and folders this call created (so a refused reproduction can remove them)."""
    created = [p for p in (Path(s.dir), Path(s.dir) / "inputs") if not p.exists()]
    for curve in ("spiral", "oval"):
        path = Path(s.dir) / "inputs" / f"paper_{curve}.csv"
        text = paper_csv(curve)
        if not path.is_file():
            created.append(path)
        if not path.is_file() or path.read_text() != text:
            atomic_write(path, text)
    return created


def run_phase(phase: Phase, launcher: list[str], validate_only: bool = False) -> int:
    """Run one phase as its own process (its own Hydra); returns its exit status. ``validate_only``
    checks every job of the phase and runs none."""
    if not validate_only:
        print(f"uavrl.reproduce: {phase.name}: {phase.what}", file=sys.stderr, flush=True)
    extra = ["--validate-only"] if validate_only else []
    pipe = subprocess.PIPE if validate_only else None
    # Its own session: a Ctrl-C reaches this process only, which passes it on as SIGTERM (a phase still
    # starting up ends quietly; one running stops at its safe point and stays resumable) and waits.
    proc = subprocess.Popen([sys.executable, "-m", f"uavrl.{phase.entry}", *phase.argv(launcher), *extra],
                            stdout=pipe, stderr=pipe, text=True, start_new_session=True)
    try:
        _, err = proc.communicate()
    except interrupt.Interrupted:
        if proc.poll() is None:
            proc.terminate()
        proc.wait()
        raise
    if validate_only and proc.returncode:
        lines = [ln for ln in (err or "").strip().splitlines() if ln.strip()]
        phase.error = lines[-1].split(": error: ", 1)[-1] if lines else f"exit {proc.returncode}"
    return proc.returncode
