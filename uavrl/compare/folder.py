"""What a comparison folder holds (its record of the experiment) and the commands that continue or
re-assemble it."""

from __future__ import annotations

import shlex
from dataclasses import replace
from pathlib import Path
from typing import Any


from uavrl.core.errors import ConfigError
from uavrl.shell.runs import refuse_foreign
from uavrl.compare.settings import CompareSettings


def continue_command(argv: list[str]) -> str:
    """The command that continues an interrupted comparison run with ``argv``: the same one (its jobs
    resume with ``resume=auto``), quoted for a POSIX shell."""
    return " ".join(["python -m uavrl.compare", *map(shlex.quote, argv)])


def assemble_command(settings: dict[str, Any]) -> str:
    """The command that rewrites a comparison's report from its folder (``settings`` as in
    compare.json: the preset's name and the folder), quoted for a POSIX shell."""
    preset = [] if settings["name"] == "default" else [f"compare={settings['name']}"]
    folder = [f"compare.dir={settings['dir']}"] if settings.get("dir") else []
    return continue_command([*preset, *folder, "only_assemble=true"])


# ---- what a comparison folder holds ----------------------------------------------------------
RECORD = "comparison.json"
"""The settings a comparison folder's jobs were run with (written before the first job)."""
SHAPING = ("compare", "compare.dir", "compare.cases", "compare.solvers", "compare.within", "only_assemble")
"""Overrides that choose what is run or reported but leave every job's experiment as it is."""
OURS = ("truth", "jobs", RECORD, "COMPARE.md", "compare.json", ".lock")


def _record(c: CompareSettings, argv: list[str], before: dict[str, Any] | None = None) -> dict[str, Any]:
    """What :data:`RECORD` holds: the experiment (preset, budget, seeds, overrides), and every case
    and solver run into the folder so far (``before``'s and this run's), which ``only_assemble``
    reports unless told otherwise."""
    seen = before or {}
    return {
        "name": c.name,
        "budget": c.budget,
        "seeds": c.seeds,
        "overrides": sorted(a for a in argv if a.split("=", 1)[0] not in SHAPING),
        "cases": list(dict.fromkeys([*seen.get("cases", []), *c.cases])),
        "solvers": list(dict.fromkeys([*seen.get("solvers", []), *c.solvers])),
    }


def experiment_argv(out: Path, c: CompareSettings, argv: list[str], assemble_only: bool) -> list[str]:
    """The overrides the jobs under ``out`` ran with: ``argv``, or for ``only_assemble`` the recorded
    preset and overrides (:data:`RECORD`, checked by :func:`check_record`)."""
    import json

    if assemble_only and (out / RECORD).is_file():
        return [f"compare={c.name}", *json.loads((out / RECORD).read_text())["overrides"]]
    return argv


def check_record(out: Path, c: CompareSettings, argv: list[str], assemble_only: bool) -> CompareSettings:
    """The comparison settings to use for ``out``: a new comparison needs a new or empty folder (or
    one of its own); a re-run must keep the recorded experiment (only ``SHAPING`` keys may change);
    ``only_assemble`` reports with the recorded budget, seeds and preset and refuses other overrides."""
    import json

    path = out / RECORD
    if not path.is_file():
        if not assemble_only:
            refuse_foreign(out, "compare.dir", "a comparison's", OURS, ("convergence_",))
        return c
    try:
        rec = json.loads(path.read_text())
        recorded = {k: rec[k] for k in ("name", "budget", "seeds", "overrides")}
    except (OSError, ValueError, KeyError, TypeError):
        raise ConfigError(
            f"compare.dir={str(out)!r}: {RECORD} is unreadable: remove it or choose another folder"
        ) from None
    if assemble_only:
        other = [a for a in argv if a.split("=", 1)[0] not in SHAPING]
        if other:
            raise ConfigError(f"only_assemble=true reports the jobs as they were run ({path}): leave out {other[0]}")
        given = {a.split("=", 1)[0] for a in argv}
        # the cases and solvers run into the folder, unless the command line picks some
        shown = {
            k: tuple(map(str, rec[k]))
            for k in ("cases", "solvers")
            if f"compare.{k}" not in given and isinstance(rec.get(k), list) and rec[k]
        }
        return replace(c, name=recorded["name"], budget=recorded["budget"], seeds=recorded["seeds"], **shown)
    now = _record(c, argv)
    for k in ("name", "budget", "seeds", "overrides"):
        if now[k] != recorded[k]:
            raise ConfigError(
                f"compare.dir={str(out)!r} holds a comparison run with {k}={recorded[k]!r} (now "
                f"{now[k]!r}): run it with the same settings, or choose another compare.dir"
            )
    return c
