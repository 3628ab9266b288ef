"""The one way every entry point runs: compose -> validate (every job of a sweep) -> run folder -> compute.

An entry point is an :class:`Entry`: its config name, ``prepare`` (validate the whole config and
build what the run needs, side-effect free, resource estimates included), ``run`` (compute into a
:class:`~uavrl.shell.runs.RunFolder`) and the config keys a resume may change. :func:`main` gives it:

* one line on stderr and exit status 2 for any bad input, before anything is written;
* ``-m`` sweeps expanded by Hydra's own parser, every job validated before the first starts, then
  launched through Hydra (``hydra/launcher=joblib|submitit_local|submitit_slurm|ray``);
* a fresh run folder per run (:meth:`RunFolder.create`), locked while it computes;
* ``resume=RUN``: the only way to continue a run; overrides on the same command line may change
  only the keys the entry point lists (budget, report resolution, logger, limits), any other is
  refused naming it; ``resume=auto`` continues (or skips, when finished) the run already in the
  run's own folder if it is the same experiment, else starts it;
* the digest (SHA-256) of every input file (``Entry.inputs``: a designs CSV; the plugin modules) is
  recorded in ``run.json``; a resume whose inputs changed is refused, naming the file;
* a finished run whose outputs (``Entry.outputs``) are missing or corrupt is rebuilt by ``resume=``
  from what it kept (its checkpoint, its streamed rows; a run that keeps none is computed again
  from its seed);
* SIGINT / SIGTERM: exit status 130 / 143, leaving a resumable run or nothing.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import sys
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from uavrl.core import interrupt, stop
from uavrl.configuration.config import (
    SweepComposer,
    check_sections,
    compose,
    config_dir,
    expand_globs,
    is_sweep_override,
    resolve_keys,
    sweep_jobs,
)
from uavrl.core.errors import ConfigError
from uavrl.shell.estimates import clear_progress, expected_words, job_starting, set_progress
from uavrl.shell.launchers import check_launcher
from uavrl.shell.runs import CONFIG_FILE, LOG_FILE, RUN_FILE, RunFolder, ensure_folder, logged_stderr, source_revision
from uavrl.configuration.schema import entry_groups

HYDRA_FLAGS = (
    "--cfg",
    "-c",
    "--info",
    "-i",
    "--hydra-help",
    "--shell-completion",
    "-sc",
    "--package",
    "-p",
    "--resolve",
    "--config-path",
    "-cp",
    "--config-name",
    "-cn",
    "--config-dir",
    "-cd",
    "--experimental-rerun",
    "--version",
)
VALUE_FLAGS = (
    "--cfg",
    "-c",
    "--package",
    "-p",
    "--config-path",
    "-cp",
    "--config-name",
    "-cn",
    "--config-dir",
    "-cd",
    "--experimental-rerun",
)
"""Hydra's flags that take the next word as their value."""
INFO_CHOICES = ("all", "config", "defaults", "defaults-tree", "plugins", "searchpath")
"""The optional value of ``--info``."""
MULTIRUN_FLAGS = ("-m", "--multirun")
VALIDATE_FLAG = "--validate-only"
"""Validate the command line (every job of a sweep) and exit: 0 if all is well, 2 with the first error."""


@dataclass
class Entry:
    """One entry point (``python -m uavrl.<name>``)."""

    name: str
    prepare: Callable[[DictConfig], Any]
    run: Callable[[Any, RunFolder, bool], int]
    may_change: tuple[str, ...] = ("limits",)
    doc: str = ""
    check_resumable: Callable[[RunFolder], None] | None = None
    """Checks a run folder about to be continued (its checkpoint, say) before anything is written."""
    writes: Callable[[Any], Any] | None = None
    """The prepared job -> :class:`uavrl.shell.resources.Outputs`: everything the run will write (numbers,
    figures, checkpoints, logs), checked against the disk before the run folder exists."""
    continues_alone: bool = True
    """Whether ``resume=<its run folder>`` continues an interrupted run; a comparison's job does not (the
    comparison's own command continues it, and prints that command)."""
    check_kept: Callable[[Any, RunFolder], None] | None = None
    """Checks what a run about to be continued kept (its maps, say) against the prepared job."""
    inputs: Callable[[DictConfig], dict[str, str]] | None = None
    """The input files a config reads, by key (``{"designs": "A.csv"}``): their digests are recorded."""
    outputs: tuple[str, ...] = ("result.json",)
    """The files a finished run holds (relative paths); one missing or corrupt makes it unfinished."""
    sections: tuple[str, ...] = ()
    """The config groups whose own settings ``prepare`` always validates: checked first
    (:func:`uavrl.configuration.config.check_sections`), so their refusals need no physics (no torch)."""

    command: str = ""
    """How the user runs it, when not ``uavrl.<name>`` (``uavrl.amortize query``)."""
    reports_only: tuple[str, ...] = ()
    """Config groups that choose what is reported around a run, never what it computes (a plan cell's
    ``plan.*``): a finished run whose config differs only there is unchanged (nothing to do)."""

    @property
    def prog(self) -> str:
        return self.command or f"uavrl.{self.name}"


# ---- helpers ------------------------------------------------------------------------------------
def _flat(cfg: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(cfg, dict):
        for k, v in cfg.items():
            out.update(_flat(v, f"{prefix}{k}."))
        if not cfg and prefix:
            out[prefix[:-1]] = {}
        return out
    out[prefix[:-1]] = cfg
    return out


def _allowed(key: str, may_change: tuple[str, ...]) -> bool:
    return any(key == p or key.startswith(p + ".") for p in may_change)


def fingerprint(cfg: DictConfig, may_change: tuple[str, ...]) -> str:
    """A hash of everything that defines the experiment (every key but the ones a resume may change)."""
    flat = _flat(OmegaConf.to_container(cfg, resolve=True))
    keep = {k: v for k, v in sorted(flat.items()) if not _allowed(k, (*may_change, "resume"))}
    return hashlib.sha256(repr(keep).encode()).hexdigest()[:16]


SEARCHPATH = "hydra.searchpath="


def task_overrides(argv: list[str]) -> list[str]:
    """The overrides that define the experiment: not Hydra's own (but ``hydra.searchpath``, which
    finds a plugin's configs), not ``resume``."""
    return [
        a
        for a in argv
        if not a.startswith("-") and (a.startswith(SEARCHPATH) or not a.startswith(("hydra.", "hydra/", "resume=")))
    ]


SIGPIPE_STATUS = 128 + 13
"""The exit status of a command whose reader closed the pipe (``--help | head``), as a shell reports a
process that SIGPIPE ended."""


def reader_gone() -> int:
    """A write to a pipe whose reader has gone (``--help | head``): nothing more to say to anyone, so
    no line and no traceback; stdout is pointed at /dev/null so that the interpreter's last flush
    cannot fail again. Returns :data:`SIGPIPE_STATUS`."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # no real stdout to point anywhere
        pass
    return SIGPIPE_STATUS


def _fail(entry: Entry, msg: str) -> int:
    print(f"{entry.prog}: error: {msg}", file=sys.stderr)
    return 2


def run_study(
    prog: str, body: Callable[[], int], kept: str | Callable[[], str], internal: tuple[type[BaseException], ...] = ()
) -> int:
    """The exit status of a command that is not one Hydra job (the studies compare, reproduce and
    plan, and bench), with the entry points' one-line rules (:func:`main` keeps them for a Hydra
    job): a refusal of bad input (ConfigError) is ``<prog>: error: <why>`` and 2; SIGINT / SIGTERM
    (:mod:`uavrl.core.interrupt`, installed here) is ``<prog>: interrupted by signal <n>; <kept>`` and
    128 + n, ``kept`` saying what stays and how to go on (a callable: computed then); an error of
    ``internal`` (a bug the command detected, not bad input) is ``<prog>: <error>`` and 1."""
    interrupt.install()
    try:
        return body()
    except BrokenPipeError:
        return reader_gone()
    except interrupt.Interrupted as e:
        print(f"{prog}: interrupted by signal {e.signum}; {kept() if callable(kept) else kept}", file=sys.stderr)
        return 128 + e.signum
    except ConfigError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    except internal as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 1


def print_help(doc: str, config_name: str) -> None:
    """``--help``: the entry point's docstring and the config groups it composes, with their options."""
    print(doc.strip())
    root = config_dir()
    groups = entry_groups(config_name)
    print("\nConfig groups (group=option); any key can be set with key=value:")
    for g in groups:
        opts = sorted(p.stem for p in (root / g).glob("*.yaml"))
        print(f"  {g}: {', '.join(opts)}")
    print("Hydra's own flags (--cfg job, --info, -m ...) work as usual.")


# ---- the run of one job -------------------------------------------------------------------------
def prepare(entry: Entry, cfg: DictConfig) -> Any:
    """``entry.prepare(cfg)`` after the settings of its :attr:`Entry.sections` are checked
    (:func:`uavrl.configuration.config.check_sections`: the refusals that need no physics come first, without
    importing torch)."""
    check_sections(entry.name, cfg, entry.sections)
    return entry.prepare(cfg)


class _Unset:
    def __repr__(self) -> str:
        return "(unset)"


UNSET = _Unset()
"""A key one of two configs lacks (in :func:`_diff`)."""


def _diff(a: DictConfig, b: DictConfig) -> dict[str, tuple[Any, Any]]:
    fa, fb = (_flat(OmegaConf.to_container(x, resolve=True)) for x in (a, b))
    return {
        k: (fa.get(k, UNSET), fb.get(k, UNSET))
        for k in sorted(set(fa) | set(fb))
        if fa.get(k, UNSET) != fb.get(k, UNSET)
    }


def _culprit(key: str, overrides: list[str]) -> tuple[str, str]:
    """The override behind a changed ``key`` and the key it sets (``curve=oval``, ``curve`` behind
    ``curve.a``), else ``key`` twice."""
    for o in overrides:
        k = o.split("=", 1)[0].lstrip("+~")
        if key == k or key.startswith(k + "."):
            return o, k
    return key, key


def resumed_config(entry: Entry, folder: RunFolder, overrides: list[str]) -> DictConfig:
    """The saved config of ``folder`` with the changes ``overrides`` make to it, if they are allowed."""
    try:
        saved = OmegaConf.load(folder.file(CONFIG_FILE))
    except Exception as e:  # noqa: BLE001 (a damaged YAML of any kind)
        raise ConfigError(f"resume={folder.path}: {CONFIG_FILE} is unreadable: {str(e).splitlines()[0]}") from None
    if not isinstance(saved, DictConfig):
        raise ConfigError(f"resume={folder.path}: {CONFIG_FILE} does not hold a config")
    if not overrides:
        return saved
    before = list(folder.info.get("overrides", []))
    changes = _diff(compose(entry.name, before), compose(entry.name, before + overrides))
    for key, (old, new) in changes.items():
        if not _allowed(key, entry.may_change):
            what, its_key = _culprit(key, overrides)
            change = f"{old!r} -> {new!r}" if its_key == key else f"{key}: {old!r} -> {new!r}"
            raise ConfigError(
                f"resume: {what} cannot change on resume ({change}: that is another "
                f"experiment; start a new run); allowed: {', '.join(entry.may_change)}"
            )
    OmegaConf.set_struct(saved, False)
    for key, (_, new) in changes.items():
        if new is UNSET:
            parent, _, leaf = key.rpartition(".")
            node = OmegaConf.select(saved, parent) if parent else saved
            if node is not None and leaf in node:
                del node[leaf]
        else:
            OmegaConf.update(saved, key, new, force_add=True)
    return saved


def _digest(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def input_digests(entry: Entry, cfg: DictConfig) -> dict[str, dict[str, str]]:
    """``{key: {"path", "sha256"}}`` of every input file of ``cfg``: the entry's own (a designs CSV)
    and each plugin module (``plugin:<module>``)."""
    import importlib.util

    from uavrl.core.plugins import plugin_modules

    files = {k: v for k, v in (entry.inputs(cfg) if entry.inputs else {}).items() if v is not None}
    for name in plugin_modules():
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        if spec is not None and spec.origin and os.path.isfile(spec.origin):
            files[f"plugin:{name}"] = spec.origin
    out = {}
    for key, path in files.items():
        try:
            out[key] = {"path": str(Path(path).absolute()), "sha256": _digest(path)}
        except OSError:
            pass  # a missing input is the entry's own error (prepare names it)
    return out


def check_inputs(entry: Entry, folder: RunFolder, cfg: DictConfig) -> None:
    """Refuse to continue ``folder`` if an input file it recorded changed, is gone or is new."""
    recorded = folder.info.get("inputs")
    if not isinstance(recorded, dict):
        return  # a run from before inputs were recorded
    now = input_digests(entry, cfg)
    for key in sorted(set(recorded) | set(now)):
        old, new = recorded.get(key), now.get(key)
        if old == new:
            continue
        if old is None:
            what = f"{key}={new['path']!r} is an input the run did not have"
        elif new is None:
            what = f"{key}={old.get('path')!r} is gone (missing, or no longer loaded)"
        elif old.get("path") != new["path"]:
            what = f"{key} now reads {new['path']!r}, the run read {old.get('path')!r}"
        else:
            what = (
                f"{key}={new['path']!r} changed since the run started (sha256 {str(old.get('sha256'))[:12]} -> "
                f"{new['sha256'][:12]})"
            )
        raise ConfigError(
            f"resume={folder.path}: {what}: a resume would mix inputs; restore the file or start a new run"
        )


def lost_outputs(entry: Entry, folder: RunFolder) -> list[str]:
    """The outputs of ``entry`` that ``folder`` lacks or holds corrupt (unreadable JSON, map or archive)."""
    import json

    import numpy as np

    lost = []
    for rel in entry.outputs:
        path = folder.file(rel)
        try:
            if path.is_symlink() or not path.is_file():
                raise ValueError("missing")
            if rel.endswith(".json"):
                json.loads(folder.read_text(rel))
            elif rel.endswith(".jsonl"):
                [json.loads(ln) for ln in folder.read_lines(rel)]
            elif rel.endswith(".npy"):
                np.load(path, mmap_mode="r")
            elif rel.endswith(".npz"):
                with np.load(path) as z:
                    list(z.keys())
        except Exception:  # noqa: BLE001 (a corrupt file of any kind)
            lost.append(rel)
    return lost


def same_config(saved_yaml: str | None, cfg: DictConfig, ignore: tuple[str, ...] = ()) -> bool:
    """Whether a run folder's stored config (``saved_yaml``, its config.yaml) is ``cfg``'s, keys under
    ``ignore`` aside; a stored config that does not parse is another."""
    if saved_yaml == OmegaConf.to_yaml(cfg, resolve=True):
        return True
    if saved_yaml is None or not ignore:
        return False
    try:
        saved = OmegaConf.to_container(OmegaConf.create(saved_yaml), resolve=False)
    except Exception:  # noqa: BLE001 - an unreadable stored config is simply not this one
        return False

    def kept(c: Any) -> dict[str, Any]:
        return {k: v for k, v in _flat(c).items() if not _allowed(k, ignore)}

    return kept(saved) == kept(OmegaConf.to_container(cfg, resolve=True))


def _unchanged_and_done(folder: RunFolder, cfg: DictConfig, entry: Entry, say: bool = True) -> bool:
    """Whether ``folder`` holds this config's finished run with all its outputs (``say``: print what
    is lost when they are not)."""
    if folder.info.get("status") != "done" or not same_config(folder.read_text(CONFIG_FILE), cfg, entry.reports_only):
        return False
    lost = lost_outputs(entry, folder)
    if lost and say:
        print(
            f"{folder.path} is finished but {', '.join(lost)} is missing or corrupt: rebuilding it from what "
            "the run kept",
            file=sys.stderr,
        )
    return not lost


def auto_folder(entry: Entry, cfg: DictConfig, run_dir: Path, key: str) -> RunFolder | None:
    """The run ``resume=auto`` continues in ``run_dir`` (None when there is none yet); ConfigError
    (one line) when the folder holds another experiment's run or its inputs changed. Sweep validation
    calls it too, so a re-run under other physics is refused before any job starts."""
    if not (run_dir / "run.json").is_file():
        return None
    folder = RunFolder.open(run_dir, entry=entry.name, key=key)
    if folder.info.get("fingerprint") != fingerprint(cfg, entry.may_change):
        raise ConfigError(
            f"{key}={str(run_dir)!r} holds another experiment's run (resume=auto continues "
            "only the same experiment): choose another folder"
        )
    check_inputs(entry, folder, cfg)
    return folder


def check_writes(entry: Entry, prepared: Any, where: Path) -> None:
    """Refuse (ConfigError, one line) a prepared run whose outputs (:attr:`Entry.writes`, bytes) the
    disk at ``where`` (its run folder, which need not exist yet), or ``limits.disk_gib``, cannot take.
    Part of every validation (a single run, ``--validate-only``, every job of a sweep), so a run
    that cannot be written is refused before anything is."""
    if entry.writes is None:
        return
    from uavrl.shell.resources import check_disk, current_ledger

    out = entry.writes(prepared)
    if out is not None:
        check_disk(out.bytes, out.limits, where, out.what, out.hint)
        ledger = current_ledger()
        if ledger is not None and out.figures:
            ledger.add_figures(out.figures)
            ledger.add_imports(("matplotlib.pyplot",))


def run_job(
    entry: Entry, cfg: DictConfig, run_dir: Path, overrides: list[str], *, unique: bool, key: str = "hydra.run.dir"
) -> int:
    """Validate, open (or resume) the run folder, compute; returns the exit status. The folder's
    lock is released whatever happens, a refusal after it was taken included (so a process that
    goes on, a comparison running its jobs in process, does not keep it)."""
    held: list[RunFolder] = []
    try:
        return _run_job(entry, cfg, run_dir, overrides, unique, key, held)
    finally:
        for folder in held:
            folder.unlock()


def _run_job(
    entry: Entry, cfg: DictConfig, run_dir: Path, overrides: list[str], unique: bool, key: str, held: list[RunFolder]
) -> int:
    resume = cfg.get("resume")
    if resume is not None and not str(resume).strip():
        raise ConfigError(
            f"resume={str(resume)!r} names no run folder: give resume=RUN_FOLDER, or resume=auto, "
            "or leave resume out to start a new run"
        )
    folder: RunFolder | None = None
    resumed = False
    if resume not in (None, "auto"):
        folder = RunFolder.open(Path(str(resume)), entry=entry.name)
        folder.lock()
        held.append(folder)
        cfg = resumed_config(entry, folder, [o for o in overrides if not o.startswith("resume=")])
        check_inputs(entry, folder, cfg)
        resumed = True
        overrides = list(folder.info.get("overrides", [])) + [o for o in overrides if not o.startswith("resume=")]
    elif resume == "auto" and (folder := auto_folder(entry, cfg, run_dir, key)) is not None:
        if _unchanged_and_done(
            folder, cfg, entry, say=False
        ):  # a finished job of a re-run sweep: nothing to check or do
            print(f"{folder.path} is finished and nothing changed: nothing to do", file=sys.stderr)
            return 0
        folder.lock()
        held.append(folder)
        resumed = True
    prepared = prepare(entry, cfg)
    if folder is not None and entry.check_resumable is not None:
        entry.check_resumable(folder)
    if folder is not None and entry.check_kept is not None:
        entry.check_kept(prepared, folder)
    check_writes(entry, prepared, run_dir if folder is None else folder.path)
    interrupt.pause_point("validated")
    fresh = folder is None
    new_yaml = OmegaConf.to_yaml(cfg, resolve=True)
    if not fresh and _unchanged_and_done(folder, cfg, entry):
        folder.unlock()
        print(f"{folder.path} is finished and nothing changed: nothing to do", file=sys.stderr)
        return 0
    if fresh:
        OmegaConf.set_struct(cfg, False)
        info = {
            "entry": entry.name,
            "overrides": overrides,
            "fingerprint": fingerprint(cfg, entry.may_change),
            "argv": sys.argv[1:],
            "pid": os.getpid(),
            "inputs": input_digests(entry, cfg),
            "source": source_revision(),
        }
        folder = RunFolder.create(run_dir, key=key, config_yaml=new_yaml, info=info, unique=unique)
    try:  # from here on the folder exists: whatever happens, it stays a resumable run
        if fresh:
            folder.lock()
            held.append(folder)
        else:
            folder.write_text(CONFIG_FILE, new_yaml)
        folder.update_info(status="running", pid=os.getpid())
        interrupt.pause_point("created")
        with logged_stderr(folder.path / LOG_FILE):
            print(f"run folder: {folder.path}", file=sys.stderr)
            code = entry.run(prepared, folder, resumed)
    except interrupt.Interrupted as e:
        folder.update_info(status="interrupted")
        if entry.continues_alone:
            print(
                f"{entry.prog}: interrupted by signal {e.signum}; continue with: python -m {entry.prog} "
                f"{shlex.quote(f'resume={folder.path}')}",
                file=sys.stderr,
            )
        else:
            print(
                f"{entry.prog}: interrupted by signal {e.signum}; the job {folder.path} is kept and resumes "
                "when its sweep runs again",
                file=sys.stderr,
            )
        e.reported = True
        raise
    except BaseException:
        folder.update_info(status="failed")
        raise
    finally:
        folder.unlock()
    folder.update_info(status="done" if code == 0 else "failed")
    return code


# ---- the command line ---------------------------------------------------------------------------
def _single(entry: Entry, argv: list[str]) -> int:
    cfg = compose(entry.name, argv, return_hydra_config=True)
    run_dir = Path(str(cfg.hydra.run.dir))
    OmegaConf.set_struct(cfg, False)
    cfg.pop("hydra")
    unique = not any(a.startswith("hydra.run.dir=") for a in argv) and cfg.get("resume") != "auto"
    return run_job(entry, cfg, run_dir, task_overrides(argv), unique=unique)


def validate_sweep(entry: Entry, argv: list[str]) -> int:
    """Check every job of the sweep ``argv`` (``-m`` and overrides) as ``--validate-only`` does;
    returns the number of jobs, ConfigError (one line) at the first that fails. Writes nothing.
    :mod:`uavrl.shell.orchestrator` calls it for every phase of a comparison or a reproduction."""
    argv, _ = flags_first(argv)
    argv = expand_globs(entry.name, argv)
    _check_sweep_resume(argv)
    return _validate_sweep(entry, argv)


def _validate_sweep(entry: Entry, argv: list[str]) -> int:
    overrides = [a for a in argv if not a.startswith("-")]
    jobs = sweep_jobs(entry.name, overrides)
    swept = {o.split("=", 1)[0] for o in overrides if is_sweep_override(o)}
    composer = SweepComposer(entry.name, swept)
    subdirs: dict[str, int] = {}
    for i, job in enumerate(jobs):
        which = " ".join(o for o in job if o.split("=", 1)[0] in swept) or "(defaults)"
        with job_record() as record:
            record.finished = _validate_job(entry, composer, job, i, len(jobs), which, subdirs)
    return len(jobs)


def _estimated_sweep(entry: Entry, argv: list[str]) -> tuple[int, tuple[float, ...]]:
    """Validate the sweep ``argv``; returns its jobs and, when no study around it announces its own
    progress (:data:`uavrl.shell.estimates.PROGRESS_ENV`), each job's expected seconds here (else ())."""
    from uavrl.shell.estimates import PROGRESS_ENV, imports_seconds, job_seconds
    from uavrl.shell.resources import time_ledger

    if os.environ.get(PROGRESS_ENV):
        return _validate_sweep(entry, argv), ()
    with time_ledger() as ledger:
        n = _validate_sweep(entry, argv)
    expected = [job_seconds(job) for job in ledger.jobs]
    if expected:  # the libraries the jobs import, once in this process
        expected[0] += imports_seconds(ledger.jobs)
    return n, tuple(expected)


@dataclass
class _Validating:
    finished: bool = False
    """Whether the job is already done (``resume=auto``): it will compute nothing."""


@contextmanager
def job_record() -> Iterator[_Validating]:
    """Record one sweep job's work and the seconds its validation took in the open time ledger
    (:class:`uavrl.shell.resources.JobRecord`, for :mod:`uavrl.shell.estimates`); nothing outside a ledger.
    A job found finished records no work."""
    from uavrl.shell.resources import JobRecord, current_ledger, time_ledger

    state = _Validating()
    if current_ledger() is None:
        yield state
        return
    t0 = time.perf_counter()
    with time_ledger() as one:
        yield state
    done = state.finished
    current_ledger().add_job(
        JobRecord(
            [] if done else one.work,
            [] if done else one.updates,
            time.perf_counter() - t0,
            0 if done else one.figures,
            frozenset() if done else frozenset(one.imports),
        )
    )


def _validate_job(
    entry: Entry, composer: SweepComposer, job: list[str], i: int, n: int, which: str, subdirs: dict[str, int]
) -> bool:
    """Check sweep job ``i`` of ``n`` (its run folder not shared with an earlier job's, ``subdirs``);
    returns whether it is already finished (``resume=auto``)."""
    try:
        cfg = composer.compose(job)
        check_launcher(cfg.hydra.launcher)
        subdir = _job_subdir(cfg, i)
        sweep_dir = Path(str(cfg.hydra.sweep.dir))
        OmegaConf.set_struct(cfg, False)
        cfg.pop("hydra")
        prepared = prepare(entry, cfg)
        finished = _finished_job(entry, cfg, sweep_dir / subdir)
        if not finished:  # (a finished job writes nothing)
            check_writes(entry, prepared, sweep_dir / subdir)
    except ConfigError as e:
        raise e.within(f"sweep job {i} of {n} ({which})") from None
    if subdir in subdirs:
        raise ConfigError(
            f"hydra.sweep.subdir: sweep jobs {subdirs[subdir]} and {i} of {n} would share "
            f"the run folder {subdir!r}: use a subdir that tells the jobs apart "
            "(the default, or one with ${hydra.job.num})"
        )
    subdirs[subdir] = i
    return finished


def _finished_job(entry: Entry, cfg: DictConfig, run_dir: Path) -> bool:
    """For a job with ``resume=auto``: whether ``run_dir`` holds its finished run with every output
    (the job will do nothing); ConfigError (one line) when the folder holds another experiment's run
    or its inputs changed (:func:`auto_folder`). False for any other job."""
    if cfg.get("resume") != "auto":
        return False
    resolved = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    folder = auto_folder(entry, resolved, run_dir, "hydra.sweep.dir")
    return folder is not None and _unchanged_and_done(folder, resolved, entry, say=False)


def settle_sweep(entry: Entry, argv: list[str], wait_s: float = 10.0) -> int:
    """After an interrupted sweep: every job folder still marked ``running`` whose process is gone
    (its lock is free; a launcher's worker may take up to ``wait_s`` s to end) is marked
    ``interrupted``; returns how many. A job still locked after ``wait_s`` is left as it is."""
    import time

    try:
        cfg = compose(entry.name, [a for a in _first_job(argv) if not a.startswith("-")], return_hydra_config=True)
        root = Path(str(cfg.hydra.sweep.dir))
    except (ConfigError, interrupt.Interrupted):
        return 0
    marked, deadline = 0, time.monotonic() + wait_s
    for info in sorted(root.glob(f"**/{RUN_FILE}")) if root.is_dir() else []:
        try:
            folder = RunFolder.open(info.parent, entry=entry.name, key="hydra.sweep.dir")
            if folder.info.get("status") != "running":
                continue
            while True:
                try:
                    folder.lock()
                    break
                except ConfigError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.2)
        except (ConfigError, OSError, ValueError):
            continue
        try:
            folder.update_info(status="interrupted")
            marked += 1
        finally:
            folder.unlock()
    return marked


def _job_subdir(cfg: DictConfig, num: int) -> str:
    """The run folder of sweep job ``num`` inside the sweep folder (``hydra.sweep.subdir`` resolved
    as the launcher will: ``hydra.job.num`` and ``hydra.job.id`` are the job's number)."""
    OmegaConf.update(cfg, "hydra.job.num", num, force_add=True)
    OmegaConf.update(cfg, "hydra.job.id", str(num), force_add=True)
    resolve_keys(cfg, ("hydra.sweep.subdir",))
    return os.path.normpath(str(cfg.hydra.sweep.subdir))


PINNED_SWEEP_DIR = "UAVRL_PINNED_SWEEP_DIR"
"""Environment variable holding the sweep folder :func:`_pin_sweep_dir` resolved (for the jobs)."""


def _pin_override(path: str) -> str:
    escaped = path.replace("\\", "\\\\").replace("'", "\\'")
    return f"hydra.sweep.dir='{escaped}'"


def _pin_sweep_dir(entry: Entry, argv: list[str]) -> list[str]:
    """``argv`` with the sweep folder resolved once. A default ``hydra.sweep.dir`` holding
    ``${now:...}`` resolves anew at every composition, so the folder checked before the sweep,
    Hydra's own and the one :func:`settle_sweep` looks in after an interrupt could be three
    different seconds; pinned, they are one. The jobs do not count the pin as the user's choice of
    folder (:func:`_hydra_task`). A ``hydra.sweep.dir`` on the command line stays the user's choice,
    its interpolations resolved once too. A command that does not compose is left as it is (the
    validation names its error)."""
    given = [
        i for i, a in enumerate(argv) if not a.startswith("-") and a.split("=", 1)[0].lstrip("+~") == "hydra.sweep.dir"
    ]
    if given and "${" not in argv[given[-1]]:
        return argv
    try:
        cfg = compose(entry.name, [a for a in _first_job(argv) if not a.startswith("-")], return_hydra_config=True)
        path = str(cfg.hydra.sweep.dir)
    except ConfigError:
        return argv
    if given:
        return [*(a for i, a in enumerate(argv) if i not in given), _pin_override(path)]
    os.environ[PINNED_SWEEP_DIR] = path
    return [*argv, _pin_override(path)]


def _check_sweep_dir(entry: Entry, argv: list[str]) -> None:
    """Refuse, before Hydra creates it, a ``hydra.sweep.dir`` that cannot be created or written."""
    cfg = compose(entry.name, [a for a in _first_job(argv) if not a.startswith("-")], return_hydra_config=True)
    path = Path(str(cfg.hydra.sweep.dir))
    ensure_folder(path, "hydra.sweep.dir", path)


def _hydra_task(entry: Entry) -> Callable[[DictConfig], Any]:
    def task(cfg: DictConfig) -> Any:
        from hydra.core.hydra_config import HydraConfig

        hc = HydraConfig.get()
        run_dir = Path(hc.runtime.output_dir)
        pinned = os.environ.get(PINNED_SWEEP_DIR)
        pin = None if pinned is None else _pin_override(pinned)
        chosen = [
            o
            for o in hc.overrides.hydra
            if o.startswith(("hydra.sweep.dir=", "hydra.sweep.subdir=", "hydra.run.dir=")) and o != pin
        ]
        OmegaConf.set_struct(cfg, False)
        cfg = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
        unique = not chosen and cfg.get("resume") != "auto"
        try:
            overrides = list(hc.overrides.task) + [o for o in hc.overrides.hydra if o.startswith(SEARCHPATH)]
            job_starting()
            code = run_job(entry, cfg, run_dir, overrides, unique=unique, key="hydra.sweep.dir")
        except ConfigError as e:
            print(f"{entry.prog}: error: {e}", file=sys.stderr)
            raise SystemExit(2) from None
        except interrupt.Interrupted as e:
            raise SystemExit(128 + e.signum) from None
        if code:
            raise SystemExit(code)
        return code

    return task


def _first_job(argv: list[str]) -> list[str]:
    """Hydra's information flags (``--cfg``, ``--info``) show one config: with ``-m`` they show the
    sweep's first job (the launcher's settings are the same for all)."""
    if not any(a in MULTIRUN_FLAGS for a in argv):
        return argv
    from hydra.core.override_parser.overrides_parser import OverridesParser

    out = []
    for a in argv:
        if a in MULTIRUN_FLAGS:
            continue
        if not a.startswith("-") and "=" in a and is_sweep_override(a):  # (a flag's value has no "=")
            o = OverridesParser.create().parse_override(a)
            a = f"{o.get_key_element()}={next(iter(o.sweep_string_iterator()))}"
        out.append(a)
    return out


def flags_first(argv: list[str]) -> tuple[list[str], dict[str, str | None]]:
    """The command line with Hydra's flags (and their values) moved before the overrides, as Hydra's
    parser needs them (``a=1 -m b=2`` is ``-m a=1 b=2``), and the flags given: ``{flag: value}``."""
    flags: list[str] = []
    given: dict[str, str | None] = {}
    rest: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        name, eq, attached = a.partition("=")
        if a.startswith("-") and name in (*HYDRA_FLAGS, *MULTIRUN_FLAGS):
            value: str | None = attached if eq else None
            flags.append(a)
            takes = name in VALUE_FLAGS or (
                name in ("--info", "-i") and i + 1 < len(argv) and argv[i + 1] in INFO_CHOICES
            )
            if not eq and takes and i + 1 < len(argv):
                value = argv[i + 1]
                flags.append(value)
                i += 1
            elif not eq and name in VALUE_FLAGS:
                raise ConfigError(f"{name} needs a value (see python -m uavrl.<entry> --hydra-help)")
            given[name] = value
        else:
            rest.append(a)
        i += 1
    return flags + rest, given


def _check_hydra_flags(entry: Entry, given: dict[str, str | None]) -> None:
    """Refuse, with one line, the values of Hydra's flags that cannot work for ``entry``."""
    for flag in ("--config-name", "-cn"):
        if flag in given and given[flag] != entry.name:
            raise ConfigError(
                f"{flag} {given[flag]}: python -m {entry.prog} composes its own config "
                f"{entry.name!r}; run the entry point of that config instead "
                f"(python -m uavrl.{given[flag]})"
            )
    for flag in ("--config-path", "-cp"):
        if flag in given:
            raise ConfigError(
                f"{flag} {given[flag]}: uavrl composes its own config tree; add a folder of "
                "configs with --config-dir DIR (or hydra.searchpath=[file:///DIR])"
            )
    for flag in ("--config-dir", "-cd"):
        if flag in given and not Path(str(given[flag])).is_dir():
            raise ConfigError(
                f"{flag} {given[flag]!r} is not a folder: give a folder that holds configs (group/option.yaml)"
            )
    if "--experimental-rerun" in given:
        raise ConfigError(
            f"--experimental-rerun {given['--experimental-rerun']}: uavrl runs keep no Hydra "
            "pickle (hydra.output_subdir is null); continue a run with resume=RUN_FOLDER, or "
            "repeat its overrides (run.json lists them)"
        )


def _check_sweep_resume(argv: list[str]) -> None:
    if any(a.startswith("resume=") and a not in ("resume=auto",) for a in argv):
        raise ConfigError("resume=RUN continues one run and cannot be swept; in a sweep use resume=auto")


def _hydra(entry: Entry, argv: list[str]) -> int:
    """Hand the command line to Hydra; an error of Hydra's own (a flag, a config it cannot compose)
    before the task starts is one ConfigError line."""
    import hydra

    from uavrl.configuration.config import hydra_errors
    from uavrl.core.errors import config_error_line

    started = []
    task = _hydra_task(entry)

    def tracked(cfg: DictConfig) -> Any:
        started.append(True)
        return task(cfg)

    sys.argv = [sys.argv[0], *argv]
    os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra raises its errors instead of printing several lines
    try:
        hydra.main(config_path=str(config_dir()), config_name=entry.name, version_base=None)(tracked)()
    except hydra_errors() as exc:
        if started:
            raise
        raise ConfigError(config_error_line(exc)) from None
    return 0


def main(entry: Entry, argv: list[str] | None = None) -> int:
    """Run ``entry`` on a command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    validate_only = VALIDATE_FLAG in argv
    argv = [a for a in argv if a != VALIDATE_FLAG]
    interrupt.install()
    launched = False  # whether a sweep's jobs may have written anything
    try:
        argv, given = flags_first(argv)
        if any(a in MULTIRUN_FLAGS for a in argv):
            argv = expand_globs(entry.name, argv)
        if validate_only:
            if any(a in MULTIRUN_FLAGS for a in argv):
                n = validate_sweep(entry, argv)
            else:
                cfg = compose(entry.name, argv, return_hydra_config=True)
                run_dir = Path(str(cfg.hydra.run.dir))
                OmegaConf.set_struct(cfg, False)
                cfg.pop("hydra")
                prepared = prepare(entry, cfg)
                resume = cfg.get("resume")
                check_writes(entry, prepared, run_dir if resume in (None, "auto") else Path(str(resume)))
                n = 1
            print(f"{entry.prog}: {n} job(s) valid", file=sys.stderr)
            return 0
        if any(a in ("-h", "--help") for a in argv):
            print_help(entry.doc, entry.name)
            return 0
        if any(f in HYDRA_FLAGS for f in given):
            from uavrl.core.plugins import load_plugins
            from uavrl.configuration.schema import register_schemas

            _check_hydra_flags(entry, given)
            if not any(f in given for f in ("--config-dir", "-cd")):  # (its configs are Hydra's to find)
                compose(
                    entry.name,
                    [a for a in _first_job(argv) if not a.startswith("-") and a not in given.values()],
                    return_hydra_config=True,
                )
            load_plugins()
            register_schemas(entry.name)
            return _hydra(entry, _first_job(argv))
        if any(a in MULTIRUN_FLAGS for a in argv):
            _check_sweep_resume(argv)
            argv = _pin_sweep_dir(entry, argv)  # validated, checked and run in one folder
            try:
                expected: tuple[float, ...] = ()
                n, expected = _estimated_sweep(entry, argv)
                interrupt.pause_point("sweep-validated")
                _check_sweep_dir(entry, argv)
                told = f"; expected to take {expected_words(sum(expected))} on this machine" if expected else ""
                print(f"{entry.prog}: {n} sweep job(s) validated{told}", file=sys.stderr)
                if expected:
                    set_progress(entry.prog, expected, time.time(), 0)
                # the resource tracker of a process-pool launcher (joblib) warns of the semaphores of workers
                # that an interrupt ended: noise beside the one-line message (it inherits this filter)
                os.environ.setdefault("PYTHONWARNINGS", "ignore::UserWarning:multiprocessing.resource_tracker")
                launched = True
                return _hydra(entry, argv)
            finally:
                os.environ.pop(PINNED_SWEEP_DIR, None)
                if expected:
                    clear_progress()
        return _single(entry, argv)
    except ConfigError as e:
        if stop.requested() is not None:  # a signal inside Hydra's or OmegaConf's code, reported as their error
            return _interrupted(entry, argv, launched, interrupt.Interrupted(stop.requested()))
        from uavrl.configuration.config import case_key_tail

        return _fail(entry, str(e) + case_key_tail(str(e), argv))
    except interrupt.Interrupted as e:
        return _interrupted(entry, argv, launched, e)
    except SystemExit as e:
        return int(e.code or 0) if not isinstance(e.code, str) else _fail(entry, e.code)
    except MemoryError:
        return _fail(
            entry,
            "out of memory: use a coarser resolution (coverage.grid_n, coverage.dt) or a smaller "
            "batch; limits.memory_gib sets what a run may plan for",
        )
    except BrokenPipeError:
        return reader_gone()
    except OSError as e:
        if os.environ.get("UAVRL_DEBUG"):
            traceback.print_exc()
        return _fail(entry, f"{e.strerror or e}: {e.filename or ''}".rstrip(": "))
    except Exception:
        # a signal raised inside a library's code can come out as another error (OmegaConf's clean-up
        # of a half-built node fails with AttributeError): with a stop requested, it is the interrupt
        if stop.requested() is None:
            raise
        return _interrupted(entry, argv, launched, interrupt.Interrupted(stop.requested()))


def _interrupted(entry: Entry, argv: list[str], launched: bool, e: interrupt.Interrupted) -> int:
    """The one line of an interrupted command (unless the run reported it) and its exit status
    128 + the signal's number; after a sweep launched, its jobs stopped mid-run are marked."""
    try:
        stopped = settle_sweep(entry, argv) if launched else 0
    except interrupt.Interrupted:  # a second signal: leave the folders as they are
        stopped = 0
    if not getattr(e, "reported", False) and entry.continues_alone:
        where = next((a.split("=", 1)[1] for a in argv if a.startswith("hydra.sweep.dir=")), "")
        what = (
            f"the finished jobs are kept: the same command with resume=auto and hydra.sweep.dir={where} "
            "continues the sweep"
            if launched
            else "nothing was written"
        )
        if stopped:
            what += f" ({stopped} job(s) stopped mid-run are marked interrupted)"
        print(f"{entry.prog}: interrupted by signal {e.signum}; {what}", file=sys.stderr)
    return 128 + e.signum
