"""Run folders: one per run, created atomically, never shared, resumable, written atomically.

Every entry point writes its outputs into a :class:`RunFolder`:

* :meth:`RunFolder.create` prepares the folder under a hidden temporary name (``config.yaml``, the
  resolved config, and ``run.json``, what the run is) and renames it into place in one step, so a
  folder under the run's name either does not exist or holds a resumable run. The rename fails if
  the name holds anything: a run never writes into a folder that holds another's files. Default
  names (time, problem, curve, ... of the run) that are taken get a suffix ``_2``, ``_3``, ...;
  names the user chose are refused. Temporary folders left by a killed process are removed by the
  next run in the same parent.
* :meth:`RunFolder.open` opens an existing run (``resume=``) and checks it is one.
* :meth:`RunFolder.lock` holds an advisory lock while the run computes, so two processes never run
  the same folder at once.
* :meth:`RunFolder.write_text` / :meth:`write_json` replace files atomically (write, fsync, rename);
  JSON is strict (no NaN or Infinity); :meth:`append_lines` streams rows that survive an interrupt.
* Files the user did not make are never followed: every file a run writes, locks, truncates or
  reads back is opened without following symbolic links (``O_NOFOLLOW``), and a run folder that
  is a link, or holds one anywhere (``.lock``, ``maps/pc.npy``, a metrics CSV, ...), is refused
  when opened or created (:func:`refuse_links`; the planner's folder and its cells too).
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
import shutil
import socket
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

from uavrl.core.errors import ConfigError

RUN_FILE = "run.json"
CONFIG_FILE = "config.yaml"
OVERRIDES_FILE = ".hydra/overrides.yaml"
"""The run's command-line overrides as Hydra writes them (a YAML list), for tools that read Hydra's run folders."""
LOG_FILE = "run.log"
"""What the run printed on stderr (complete lines; a progress bar's last state, no escape codes)."""


def overrides_yaml(overrides: list[str]) -> str:
    """``overrides`` as a YAML list (each item a quoted string: any override text stays one item)."""
    return "".join(f"- {json.dumps(o)}\n" for o in overrides) or "[]\n"


LOCK_FILE = ".lock"
_TMP_SUFFIX = ".tmp"


def _host() -> str:
    return socket.gethostname().replace(".", "-") or "host"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def strict_json(obj: Any, indent: int | None = 2) -> str:
    """``obj`` as strict JSON; a NaN or infinity anywhere is a bug, reported with its path."""
    bad = _non_finite_path(obj, "")
    if bad is not None:
        raise ValueError(f"refusing to write a non-finite number to JSON at {bad or '<root>'}")
    return json.dumps(obj, indent=indent, allow_nan=False)


def _non_finite_path(obj: Any, path: str) -> str | None:
    if isinstance(obj, float) and not math.isfinite(obj):
        return path
    if isinstance(obj, dict):
        for k, v in obj.items():
            got = _non_finite_path(v, f"{path}.{k}" if path else str(k))
            if got is not None:
                return got
    if isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            got = _non_finite_path(v, f"{path}[{i}]")
            if got is not None:
                return got
    return None


def link_error(path: Path) -> ConfigError:
    """The one-line refusal of a symbolic link where a run file belongs."""
    return ConfigError(
        f"{path} is a symbolic link: a run writes and reads only files it made itself "
        "(remove the link, or start a new run)"
    )


def open_nofollow(path: Path, flags: int, mode: int = 0o644) -> int:
    """``os.open`` that never follows a symbolic link at ``path`` (ConfigError, one line, if it is one)."""
    try:
        return os.open(path, flags | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0), mode)
    except OSError as e:
        if e.errno == errno.ELOOP or os.path.islink(path):
            raise link_error(path) from None
        raise


def refuse_link(path: Path) -> None:
    """ConfigError (one line) if ``path`` is a symbolic link."""
    if os.path.islink(path):
        raise link_error(path)


RUN_FOLDER_WHAT = "a run folder holds only the files its run wrote"


def refuse_linked_folder(folder: Path, key: str, what: str = RUN_FOLDER_WHAT) -> None:
    """Refuse (ConfigError, one line naming ``key``) a ``folder`` that is itself a symbolic link:
    a run would write through it into a folder it did not make (``what``: what the folder holds)."""
    if os.path.islink(folder):
        raise ConfigError(f"{key}={str(folder)!r} is a symbolic link ({what}): give the folder itself")


def refuse_links(
    folder: Path, key: str, what: str = RUN_FOLDER_WHAT, fix: str = "remove it, or start a new run"
) -> None:
    """Refuse (ConfigError, one line naming ``key``) ``folder`` if it is a symbolic link or holds
    one anywhere below it: where a run's file or folder belongs, a link would make the run write
    into, or read from, something it did not make (``what``: what the folder holds; ``fix``: what
    to do). A folder that does not exist holds none. Walks the whole tree: check first that the
    folder is one of ours (a run folder, :func:`refuse_foreign`)."""
    refuse_linked_folder(folder, key, what)
    for root, dirs, files in os.walk(folder):  # (os.walk lists a linked folder, never enters it)
        for name in sorted(dirs + files):
            p = Path(root) / name
            if p.is_symlink():
                raise ConfigError(f"{key}={str(folder)!r}: {p.relative_to(folder)} is a symbolic link ({what}): {fix}")


def atomic_write(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one (a link at
    ``path`` is replaced, never written through)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}{_TMP_SUFFIX}")
    raw = data if isinstance(data, bytes) else data.encode()
    try:
        fd = open_nofollow(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.lexists(tmp):
            tmp.unlink()


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


def ensure_folder(folder: Path, key: str, path: Path, what: str = "the folder") -> None:
    """Create ``folder`` (and its parents) and check it is writable; a ConfigError names ``key=path``."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"{key}={str(path)!r}: cannot create {what}: {_why(e)}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ConfigError(f"{key}={str(path)!r}: {folder} is not writable")


def refuse_foreign(folder: Path, key: str, kind: str, ours: tuple[str, ...], prefixes: tuple[str, ...] = ()) -> None:
    """Refuse (a ConfigError naming ``key``) an existing ``folder`` holding anything but ``ours``
    (names, or names starting with one of ``prefixes``): an output folder of ``kind`` is new, empty
    or its own."""
    if not folder.is_dir():
        return
    foreign = sorted(p.name for p in folder.iterdir() if p.name not in ours and not p.name.startswith(prefixes))
    if foreign:
        shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
        raise ConfigError(
            f"{key}={str(folder)!r} holds files that are not {kind} ({shown}): choose a new or empty folder"
        )


def check_writable_folder(path: str | Path, key: str) -> None:
    """Refuse, creating nothing, a folder that cannot be created or written (a ConfigError naming ``key``):
    its nearest existing ancestor must be a folder in which a folder can be made (one is made and
    removed again to find out)."""
    probe = Path(path).absolute()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"{key}={str(path)!r}: {str(probe)!r} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(f"{key}={str(path)!r}: {str(probe)!r} is not writable")
    # permission bits are not the whole answer (root passes them on /proc, a read-only mount, a full
    # quota): a folder made and removed again in that ancestor is
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".uavrl-probe-", dir=probe))
    except OSError as e:
        raise ConfigError(
            f"{key}={str(path)!r}: no folder can be created in {str(probe)!r}: {e.strerror or e}"
        ) from None


def _taken(target: Path, key: str, resumable: bool) -> str:
    """Why the run folder ``target`` (chosen by ``key``) cannot be created: a symbolic link (a run
    never follows one: the folder it points to is named instead, where it is empty), a file, or a
    folder that holds anything."""
    if target.is_symlink():
        to = os.path.realpath(target)
        empty = os.path.isdir(to) and not os.listdir(to)
        # a sweep job's folder is hydra.sweep.dir/<subdir>: the key's value is its parent, not the link
        fix = (
            f"use {key}={to}"
            if empty and key != "hydra.sweep.dir"
            else f"remove the link, or point {key} at a new folder"
        )
        return (
            f"{key}={str(target)!r} is a symbolic link to {'the empty folder ' if empty else ''}{to!r} "
            f"(a run folder is never a link): {fix}"
        )
    what = "a file" if target.is_file() else "a folder that is not empty"
    hint = f" (continue a run with resume={target})" if resumable else ""
    return f"{key}={str(target)!r} is {what}: a new run needs a new or empty folder{hint}"


class RunFolder:
    """One run's folder (see the module docstring)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._lock_fd: int | None = None

    # ---- creating ----------------------------------------------------------------------------
    @classmethod
    def create(
        cls, path: Path, *, key: str, config_yaml: str, info: dict[str, Any], unique: bool, resumable: bool = True
    ) -> RunFolder:
        """Create the run folder ``path`` with ``config.yaml`` and ``run.json`` in one atomic step.

        ``key`` names the setting that chose the path (for messages, e.g. ``hydra.run.dir``);
        ``unique``: a taken name gets a numbered suffix instead of an error."""
        path = Path(path)
        parent = path.parent
        ensure_folder(parent, key, path, "its parent folder")
        cls._collect_stale(parent)
        tmp = parent / f".{path.name}.{_host()}.{os.getpid()}.{uuid.uuid4().hex[:8]}{_TMP_SUFFIX}"
        try:
            tmp.mkdir()
            atomic_write(tmp / CONFIG_FILE, config_yaml)
            (tmp / OVERRIDES_FILE).parent.mkdir()
            atomic_write(tmp / OVERRIDES_FILE, overrides_yaml([str(o) for o in info.get("overrides", [])]))
            atomic_write(tmp / RUN_FILE, strict_json({**info, "status": "created", "created": time.time()}))
            for attempt in range(1, 1000):
                target = path if attempt == 1 else path.with_name(f"{path.name}_{attempt}")
                try:
                    os.rename(tmp, target)
                    return cls(target)
                except OSError as e:
                    if e.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR, errno.EISDIR):
                        raise ConfigError(f"{key}={str(target)!r}: cannot create the run folder: {_why(e)}") from None
                    if os.path.islink(target) and unique:
                        continue
                    if not unique:
                        raise ConfigError(_taken(target, key, resumable)) from None
            raise ConfigError(f"{key}={str(path)!r}: no free name found (1000 suffixes taken)")
        except OSError as e:
            raise ConfigError(f"{key}={str(path)!r}: cannot write the run folder: {_why(e)}") from None
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)

    @staticmethod
    def _collect_stale(parent: Path) -> None:
        """Remove temporary run folders of processes of this host that are gone (killed with -9)."""
        host = _host()
        try:
            entries = list(parent.iterdir())
        except OSError:
            return
        for p in entries:
            name = p.name
            if not (name.startswith(".") and name.endswith(_TMP_SUFFIX) and p.is_dir()):
                continue
            parts = name[1 : -len(_TMP_SUFFIX)].rsplit(".", 3)
            if len(parts) == 4 and parts[1] == host and parts[2].isdigit() and not _pid_alive(int(parts[2])):
                shutil.rmtree(p, ignore_errors=True)

    # ---- opening -----------------------------------------------------------------------------
    @classmethod
    def open(cls, path: Path, *, entry: str, key: str = "resume") -> RunFolder:
        """Open an existing run of entry point ``entry``; ConfigError (one line) if it is none."""
        path = Path(path)
        refuse_linked_folder(path, key)
        if not path.exists():
            raise ConfigError(f"{key}={str(path)!r}: no such folder")
        if not path.is_dir():
            raise ConfigError(f"{key}={str(path)!r} is a file, not a run folder")
        folder = cls(path)
        for name in (RUN_FILE, CONFIG_FILE):
            if not (path / name).is_file():
                raise ConfigError(f"{key}={str(path)!r} is not a uavrl run folder: {name} is missing")
        try:
            info = folder.info
        except (OSError, ValueError) as e:
            raise ConfigError(f"{key}={str(path)!r}: {RUN_FILE} is unreadable: {e}") from None
        if info.get("entry") != entry:
            raise ConfigError(f"{key}={str(path)!r} is a run of uavrl.{info.get('entry')}, not of uavrl.{entry}")
        refuse_links(path, key)
        return folder

    @property
    def info(self) -> dict[str, Any]:
        """The contents of ``run.json``."""
        data = json.loads(self.read_text(RUN_FILE))
        if not isinstance(data, dict):
            raise ValueError("not a JSON object")
        return data

    def update_info(self, **fields: Any) -> None:
        """Set fields of ``run.json`` (atomically)."""
        atomic_write(self.path / RUN_FILE, strict_json({**self.info, **fields}))

    # ---- exclusive use -----------------------------------------------------------------------
    def lock(self) -> None:
        """Take the folder's advisory lock, or raise ConfigError if another process holds it."""
        import fcntl

        fd = open_nofollow(self.path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise ConfigError(f"{self.path} is in use by another running process (wait for it, or stop it)") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{_host()} {os.getpid()}\n".encode())
        self._lock_fd = fd

    def unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    # ---- writing -----------------------------------------------------------------------------
    def file(self, rel: str) -> Path:
        return self.path / rel

    def write_text(self, rel: str, text: str) -> Path:
        atomic_write(self.path / rel, text)
        return self.path / rel

    def write_json(self, rel: str, obj: Any) -> Path:
        return self.write_text(rel, strict_json(obj) + "\n")

    def append_lines(self, rel: str, lines: list[str]) -> None:
        """Append whole lines and flush them to disk (a stream that survives an interrupt)."""
        fd = open_nofollow(self.path / rel, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        with os.fdopen(fd, "w") as fh:
            fh.writelines(line.rstrip("\n") + "\n" for line in lines)
            fh.flush()
            os.fsync(fh.fileno())

    def read_text(self, rel: str) -> str:
        """The text of a run file (never through a symbolic link)."""
        with os.fdopen(open_nofollow(self.path / rel, os.O_RDONLY), "r") as fh:
            return fh.read()

    def write_npz(self, rel: str, **arrays: Any) -> Path:
        """``numpy.savez`` of ``arrays`` into the run file ``rel``, atomically."""
        import io

        import numpy as np

        buf = io.BytesIO()
        np.savez(buf, **arrays)
        atomic_write(self.path / rel, buf.getvalue())
        return self.path / rel

    def read_lines(self, rel: str) -> list[str]:
        """The complete lines of a stream (a partly written last line, from a kill, is dropped)."""
        path = self.path / rel
        if not os.path.lexists(path):
            return []
        return [ln for ln in self.read_text(rel).split("\n")[:-1] if ln.strip()]

    def keep_lines(self, rel: str, n: int) -> None:
        """Cut a stream back to its first ``n`` complete lines (before appending again on resume)."""
        lines = self.read_lines(rel)[:n]
        self.write_text(rel, "".join(ln + "\n" for ln in lines))


_SOURCE: list[dict[str, Any] | None] = []


def source_revision() -> dict[str, Any] | None:
    """The git commit of the uavrl source this process runs (``{"commit": sha, "dirty": bool}``,
    dirty: tracked files changed), or None outside a git checkout or without git. Read once."""
    if _SOURCE:
        return _SOURCE[0]
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        sha = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        status = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        ).stdout
        found: dict[str, Any] | None = {"commit": sha, "dirty": bool(status.strip())} if sha else None
    except (OSError, subprocess.SubprocessError):
        found = None
    _SOURCE.append(found)
    return found


_ESCAPES = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")
"""Terminal escape codes (cursor moves of nested progress bars, colours)."""


class _LoggedStream:
    """A text stream that writes through to ``shown`` and keeps each complete line in ``log``: a
    carriage return (a progress bar redrawn in place) keeps only what follows it, terminal escape
    codes are dropped."""

    def __init__(self, shown: Any, log: Any) -> None:
        self.shown, self.log, self.pending = shown, log, ""

    def write(self, text: str) -> int:
        n = self.shown.write(text)
        *lines, self.pending = (self.pending + _ESCAPES.sub("", text)).split("\n")
        for line in lines:
            line = line.rsplit("\r", 1)[-1]
            if line.strip():
                self.log.write(line + "\n")
        if lines:
            self.log.flush()
        return n

    def flush(self) -> None:
        self.shown.flush()

    def close_log(self) -> None:
        last = self.pending.rsplit("\r", 1)[-1]
        if last.strip():
            self.log.write(last + "\n")
        self.log.close()

    def __getattr__(self, name: str) -> Any:  # isatty, fileno, encoding: those of the shown stream
        return getattr(self.shown, name)


class logged_stderr:  # noqa: N801 (used as a context manager, like contextlib's)
    """Within the block, everything written to ``sys.stderr`` also goes, line by line, to the file
    ``path`` (appended: a resumed run adds to its log); a log that cannot be opened is skipped."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.stream: _LoggedStream | None = None
        self.saved: Any = None

    def __enter__(self) -> logged_stderr:
        import sys

        try:  # (never through a link planted at the log's name)
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW, 0o644)
            log = os.fdopen(fd, "a", encoding="utf-8")
        except OSError:
            return self
        self.saved = sys.stderr
        self.stream = _LoggedStream(sys.stderr, log)
        sys.stderr = self.stream
        return self

    def __exit__(self, *exc: object) -> None:
        import sys

        if self.stream is not None:
            if sys.stderr is self.stream:
                sys.stderr = self.saved
            self.stream.close_log()
