"""One error type for bad user input, and the range checks that raise it.

Every message names the key, the value and the allowed range, on one line, so entry points can
print it and exit with status 2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any


class ConfigError(ValueError):
    """A configuration key or a design parameter is missing, malformed or out of range.

    ``fixes``: the overrides ``(key, value)`` of the fix its message suggests first (all of that fix),
    so that a program that gives a job's keys another way (``uavrl.reproduce``'s lists) can restate it.
    """

    def __init__(self, message: str = "", fixes: Iterable[tuple[str, str]] = ()) -> None:
        super().__init__(message)
        self.fixes = tuple(fixes)

    def within(self, where: str) -> ConfigError:
        """The same refusal as ``where: message`` (a sweep's job, a phase), its fixes kept."""
        return ConfigError(f"{where}: {self}", self.fixes)


def show(value: Any) -> str:
    """A value as a message shows it: numbers in short form (``0``, ``1e+06``), strings quoted."""
    if isinstance(value, float):
        return f"{value:g}"
    return repr(value)


def as_number(key: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise ConfigError naming ``key``."""
    if isinstance(value, bool):
        raise ConfigError(f"{key}={show(value)} must be a number")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key}={show(value)} must be a number") from None
    if not math.isfinite(x):
        raise ConfigError(f"{key}={show(value)} must be a finite number")
    return x


def _bound(x: float, open_: bool, lower: bool) -> str:
    if lower:
        return f"> {x:g}" if open_ else f">= {x:g}"
    return f"< {x:g}" if open_ else f"<= {x:g}"


def check_range(
    key: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    integer: bool = False,
) -> float:
    """Check ``low (<|<=) value (<|<=) high`` and return the value as float (or int).

    Raises:
        ConfigError: one line ``key=value is out of range: allowed ...``.
    """
    x = as_number(key, value)
    if integer and x != int(x):
        raise ConfigError(f"{key}={show(value)} must be an integer")
    parts = []
    if low is not None:
        parts.append(_bound(low, low_open, True))
    if high is not None:
        parts.append(_bound(high, high_open, False))
    bad = (low is not None and (x < low or (low_open and x == low))) or (
        high is not None and (x > high or (high_open and x == high))
    )
    if bad:
        raise ConfigError(f"{key}={show(value)} is out of range: allowed {' and '.join(parts)}")
    return int(x) if integer else x


def check_choice(key: str, value: Any, allowed: Iterable[str]) -> str:
    """Check that ``value`` is one of ``allowed`` and return it."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise ConfigError(f"{key}={value!r} is not a known option: allowed {', '.join(allowed)}")
    return str(value)


def check_once(key: str, labels: Iterable[str]) -> None:
    """Refuse a list setting ``key`` naming a value twice (``labels``: each value as its jobs are named),
    with the list that names each once, in order: ``use key=[a,b]``."""
    labels = [str(v) for v in labels]
    twice = next((v for i, v in enumerate(labels) if v in labels[:i]), None)
    if twice is not None:
        once = ",".join(dict.fromkeys(labels))
        raise ConfigError(f"{key}=[{','.join(labels)}] lists {twice} more than once: use {key}=[{once}]")


def _chain(exc: BaseException) -> list[BaseException]:
    out: list[BaseException] = []
    e: BaseException | None = exc
    while e is not None and e not in out:
        out.append(e)
        e = e.__cause__ or e.__context__
    return out


def _first_line(text: object) -> str:
    return next((ln.strip() for ln in str(text).splitlines() if ln.strip()), "")


def squash(text: object) -> str:
    """``text`` on one line: its non-blank lines joined by spaces."""
    return " ".join(ln.strip() for ln in str(text).splitlines() if ln.strip())


def config_error_line(exc: BaseException) -> str:
    """One line that says what is wrong with a command line or config, from the structured fields
    of the exceptions Hydra and OmegaConf raise (the key, the value, the options), not their text."""
    from hydra.errors import MissingConfigException, OverrideParseException
    from omegaconf.errors import (
        ConfigAttributeError,
        ConfigKeyError,
        ConfigTypeError,
        InterpolationResolutionError,
        MissingMandatoryValue,
        OmegaConfBaseException,
        ValidationError,
    )

    chain = _chain(exc)
    for e in chain:
        if isinstance(e, MissingConfigException) and e.missing_cfg_file and e.options is not None:
            from uavrl.core.launcher_extras import launcher_hint

            group, _, name = e.missing_cfg_file.rpartition("/")
            options = sorted(o for o in e.options if not o.endswith("_schema"))
            hint = launcher_hint(name) if group == "hydra/launcher" else ""
            return f"unknown option {group}={name}: allowed {', '.join(options)}{hint}"
        if isinstance(e, MissingConfigException) and e.missing_cfg_file:
            return (
                f"config '{e.missing_cfg_file}' not found (a schema of a plugin that is not loaded? "
                "set UAVRL_PLUGINS; or a config dir missing from hydra.searchpath)"
            )
        if isinstance(e, OverrideParseException):
            return f"cannot parse override {e.override!r}: {_first_line(e.message)}"
    for e in chain:
        if not isinstance(e, OmegaConfBaseException) or getattr(e, "full_key", None) in (None, ""):
            continue
        key = e.full_key
        if isinstance(e, (ConfigAttributeError, ConfigKeyError)):
            allowed = _fields_of(getattr(e, "object_type", None))
            hint = f": allowed {', '.join(allowed)}" if allowed else ""
            return f"unknown config key '{key}'{hint}"
        if isinstance(e, ConfigTypeError) and "deletion" in str(e.msg or ""):
            return f"{key} cannot be deleted: every key of the schema is required (set it to a value instead)"
        if isinstance(e, MissingMandatoryValue):
            return f"{key} has no value: set {key}=..."
        if isinstance(e, ValidationError):
            return f"{key}={show(e.value)}: {_first_line(e.msg)}"
        if isinstance(e, InterpolationResolutionError):
            return f"{key}: {_first_line(e.msg)}"
        return f"{key}: {_first_line(e.msg or e)}"
    return squash(exc) or type(exc).__name__


def _fields_of(cls: object) -> list[str]:
    import dataclasses

    if isinstance(cls, type) and dataclasses.is_dataclass(cls):
        return sorted(f.name for f in dataclasses.fields(cls))
    return []
