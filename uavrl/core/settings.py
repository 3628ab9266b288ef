"""Declarative settings: a dataclass field carries its doc, unit and allowed range beside it.

A settings class is a frozen dataclass deriving from :class:`Settings` whose fields are declared
with :func:`setting`. Constructing one checks every field against its rule (one-line
:class:`~uavrl.core.errors.ConfigError` naming ``<section>.<field>``, the value and the allowed range),
then calls :meth:`Settings.check` for the rules that span several fields. The same classes are
the schemas of the config tree (:mod:`uavrl.configuration.schema` derives the Hydra schema from them), so a
range lives in exactly one place: beside the field it constrains.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields
from functools import lru_cache
from types import UnionType
from typing import Any, ClassVar, Union, get_args, get_origin, get_type_hints

from uavrl.core.errors import ConfigError, as_number, show


@dataclass(frozen=True)
class Rule:
    """What a field accepts: bounds (``ge``/``gt``/``le``/``lt``), integers only, or one of ``choices``."""

    doc: str = ""
    unit: str = ""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    integer: bool = False
    choices: tuple[str, ...] | None = None
    optional: bool = False

    def describe(self) -> str:
        """The allowed values in words, e.g. ``> 0 and <= 1000 (s)``."""
        if self.choices is not None:
            return ", ".join(self.choices)
        parts = [
            f"{op} {x:g}"
            for op, x in ((">=", self.ge), (">", self.gt), ("<=", self.le), ("<", self.lt))
            if x is not None
        ]
        text = " and ".join(parts) or ("any integer" if self.integer else "any finite number")
        if self.integer and parts:
            text = f"an integer {text}"
        return f"{text} ({self.unit})" if self.unit else text

    @property
    def bounded(self) -> bool:
        """Whether the rule says anything about a number (a bound, or integers only)."""
        return self.integer or any(x is not None for x in (self.ge, self.gt, self.le, self.lt))

    def check(self, key: str, value: Any, kind: Any = float) -> Any:
        """Return ``value`` (numbers as float or int) or raise ConfigError naming ``key``.

        ``kind`` is the field's type: numbers (``int``, ``float``) are range-checked, and so is every
        element of a list of numbers (``tuple[float, ...]``) whose rule bounds it; strings only
        against ``choices``; anything else is left to :meth:`Settings.check`."""
        if value is None and self.optional:
            return None
        if self.choices is not None:
            if value not in self.choices:
                raise ConfigError(f"{key}={show(value)} is not a known option: allowed {self.describe()}")
            return str(value)
        if (
            get_origin(kind) is tuple
            and get_args(kind)[-1:] == (Ellipsis,)
            and get_args(kind)[0] in (int, float)
            and self.bounded
            and isinstance(value, (list, tuple))
        ):
            return tuple(self.check(key, v, get_args(kind)[0]) for v in value)
        if kind not in (int, float):
            return value
        x = as_number(key, value)
        if self.integer and x != int(x):
            raise ConfigError(f"{key}={show(value)} must be an integer")
        bad = (
            (self.ge is not None and x < self.ge)
            or (self.gt is not None and x <= self.gt)
            or (self.le is not None and x > self.le)
            or (self.lt is not None and x >= self.lt)
        )
        if bad:
            raise ConfigError(f"{key}={show(value)} is out of range: allowed {self.describe()}")
        return int(x) if self.integer else x


def setting(
    default: Any = MISSING,
    *,
    doc: str = "",
    unit: str = "",
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    integer: bool = False,
    choices: tuple[str, ...] | None = None,
    optional: bool = False,
    default_factory: Any = MISSING,
) -> Any:
    """A dataclass field with its rule in ``metadata["rule"]`` (see :class:`Rule`)."""
    rule = Rule(doc, unit, ge, gt, le, lt, integer, tuple(choices) if choices is not None else None, optional)
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata={"rule": rule})
    return field(default=default, metadata={"rule": rule})


@lru_cache(maxsize=None)
def field_types(cls: type) -> dict[str, Any]:
    """The resolved type of each field of dataclass ``cls`` (``Optional[X]`` -> ``X``)."""
    out = {}
    for name, hint in get_type_hints(cls).items():
        args = [a for a in get_args(hint) if a is not type(None)]
        out[name] = args[0] if get_origin(hint) in (Union, UnionType) and len(args) == 1 else hint
    return out


@dataclass(frozen=True)
class Settings:
    """Base of frozen settings dataclasses: every field is checked against its rule on construction."""

    section: ClassVar[str] = ""

    def __post_init__(self) -> None:
        hints = field_types(type(self))
        for f in fields(self):
            rule = f.metadata.get("rule")
            if rule is not None:
                value = rule.check(self.key(f.name), getattr(self, f.name), hints[f.name])
                object.__setattr__(self, f.name, value)
        self.check()

    def key(self, name: str) -> str:
        """The config key of field ``name``, e.g. ``scenario.rho``."""
        return f"{self.section}.{name}" if self.section else name

    def check(self) -> None:
        """Rules across fields; raise ConfigError naming the keys involved."""


def rule_of(cls: type, name: str) -> Rule:
    """The rule of field ``name`` of settings class ``cls`` (so another class can share its range)."""
    return next(f.metadata["rule"] for f in fields(cls) if f.name == name)


def same_range(cls: type, name: str) -> dict[str, Any]:
    """The bounds, integer flag and unit of field ``name`` of ``cls``, as :func:`setting` keywords."""
    r = rule_of(cls, name)
    return {"unit": r.unit, "ge": r.ge, "gt": r.gt, "le": r.le, "lt": r.lt, "integer": r.integer}
