"""``python -m uavrl.reproduce [reproduce=quick] [hydra/launcher=joblib] [only_assemble=true]``.

Checks every job of every phase first (nothing runs if one is wrong), runs the phases
(:mod:`uavrl.reproduce.plan`), then writes ``REPORT.md``, ``report.html`` and ``report.json`` into
``reproduce.dir`` (:mod:`uavrl.reproduce.report`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from uavrl.core import interrupt
from uavrl.shell import app
from uavrl.configuration.config import compose, settings
from uavrl.core.errors import ConfigError
from uavrl.shell.estimates import announce
from uavrl.shell import orchestrator
from uavrl.reproduce.plan import commands, restate, write_inputs
from uavrl.reproduce.report import assemble
from uavrl.reproduce.reproduce_settings import ReproduceConfig, ReproduceSettings
from uavrl.shell.runs import check_writable_folder, refuse_foreign


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    folder: list[Path] = []  # reproduce.dir, once known

    def kept() -> str:
        if not (folder and (folder[0] / "jobs").is_dir()):  # no phase has started there: no job has run
            return "nothing was written"
        return "finished jobs are kept: run the same command again to continue"

    return app.run_study("uavrl.reproduce", lambda: _main(argv, folder), kept)


def _main(argv: list[str], folder: list[Path]) -> int:
    if any(a in ("-h", "--help") for a in argv):
        from uavrl.shell.app import print_help

        print_help(__doc__ or "", "reproduce")
        return 0
    argv, launcher, validate_only = orchestrator.split_flags(argv)
    searchpath = [a for a in argv if a.startswith("hydra.searchpath=")]  # a plugin's configs, for every phase
    try:
        if any(a in ("-m", "--multirun") for a in argv):
            raise ConfigError("uavrl.reproduce runs its own sweeps: leave out -m (pick the preset with reproduce=...)")
        cfg = compose("reproduce", argv)
        launcher += searchpath
        root = settings(ReproduceConfig, cfg, "")
        s = settings(ReproduceSettings, cfg.reproduce, "reproduce")
        if not root.only_assemble:
            check_writable_folder(s.dir, "reproduce.dir")
            refuse_foreign(Path(s.dir), "reproduce.dir", "a reproduction's", OURS)
    except ConfigError as e:
        print(f"uavrl.reproduce: error: {e}", file=sys.stderr)
        return 2
    folder.append(Path(s.dir))
    if not root.only_assemble:
        try:
            created = write_inputs(s)
        except OSError as e:
            print(f"uavrl.reproduce: error: reproduce.dir={s.dir!r}: {e.strerror or e}: {e.filename}", file=sys.stderr)
            return 2
        phases = [p for p in commands(s) if not s.phases or p.name in s.phases]
        try:  # every job of every phase, before the first runs
            v = orchestrator.validate(phases, launcher, estimate=True, prog="uavrl.reproduce")
            interrupt.pause_point("study-validated")
        except interrupt.Interrupted:
            _remove(created)  # nothing ran: the inputs written for it go too
            raise
        error = v.error
        if error is not None:
            _remove(created)
            print(f"uavrl.reproduce: error: {error} (nothing was run){_restated(s, phases, error)}", file=sys.stderr)
            return 2
        if validate_only:
            _remove(created)
            print(f"uavrl.reproduce: {len(phases)} phase(s) valid", file=sys.stderr)
        announce("uavrl.reproduce", v.jobs, v.expected, v.seconds)
        if validate_only:
            return 0
        for phase in orchestrator.announced(phases, v, "uavrl.reproduce"):
            code = orchestrator.run(phase, launcher, say="uavrl.reproduce")
            if code:
                print(
                    f"uavrl.reproduce: phase {phase.name} stopped (exit {code}); finished jobs are kept: run the same "
                    "command again to continue",
                    file=sys.stderr,
                )
                return code
    try:
        model = assemble(s, [a for a in argv if not a.startswith("-")])
    except ConfigError as e:
        print(f"uavrl.reproduce: error: {e}", file=sys.stderr)
        return 2
    out = Path(s.dir)
    missing = f" ({len(model['missing'])} job(s) missing: see the report)" if model["missing"] else ""
    print(f"written: {out / 'REPORT.md'}, {out / 'report.html'}, {out / 'report.json'}{missing}")
    return 0


def _restated(s: ReproduceSettings, phases: list[orchestrator.Phase], error: orchestrator.PhaseError) -> str:
    """How the reproduction sets what a phase's refusal names, as the message's tail: the
    ``reproduce.<list>`` override of the fix it suggests, else the lists its jobs take overrides from."""
    phase = next((p for p in phases if p.name == error.phase), None)
    if phase is None:
        return ""
    fix = restate(s, phase, error.fixes) if error.fixes else None
    if fix:
        return f"; in uavrl.reproduce: use {fix}"
    return f"; in uavrl.reproduce the jobs of phase {phase.name} take overrides from {', '.join(phase.sources)}"


OURS = ("inputs", "jobs", "figures", "REPORT.md", "report.html", "report.json")
"""What a reproduction folder holds."""


def _remove(created: list[Path]) -> None:
    """Undo what this run wrote before it was refused (deepest first; folders only when empty)."""
    for path in sorted(created, key=lambda p: len(p.parts), reverse=True):
        if path.is_file():
            path.unlink()
        elif path.is_dir() and not any(path.iterdir()):
            path.rmdir()


if __name__ == "__main__":
    sys.exit(main())
