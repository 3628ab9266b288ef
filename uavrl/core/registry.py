"""One registry type for everything a config selects by name: trajectory families (``curve=``),
problems (``problem.kind=``), agents (``agent=``), optimisers (``optimizer=``) and loggers
(``logger=``).

A :class:`Registry` is a ``dict`` from name to class, so ``name in CURVES``, ``CURVES[name]`` and
:func:`uavrl.core.errors.check_choice` work on it as on any mapping; :meth:`Registry.register` is the
class decorator a module (the package's or a plugin's, docs/extending.md) puts on its class, and
:meth:`Registry.choose` the one-line refusal of a name nobody registered.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

from uavrl.core.errors import ConfigError, check_choice

T = TypeVar("T")


class Registry(dict[str, T], Generic[T]):
    """Name -> class for one kind of thing (``what``: "curve", "agent", ...), keyed by the class
    attribute ``key`` (``name``; problems: ``kind``). ``check`` runs on every class registered (its
    own rules, e.g. a family must declare parameters) and raises ConfigError."""

    def __init__(self, what: str, key: str = "name", check: Callable[[Any], None] | None = None) -> None:
        super().__init__()
        self.what, self.key, self._check = what, key, check

    def register(self, cls: T) -> T:
        """Class decorator: make ``cls`` selectable by its ``key`` attribute. Registering a second,
        different class under a name already taken is refused (one line naming both modules); the
        same class again (a module imported twice) is accepted."""
        name = getattr(cls, self.key)
        old = self.get(name)
        if old is not None and old is not cls and _where(old) != _where(cls):
            raise ConfigError(f"{self.what} {name!r} is registered twice: {old.__module__} and {cls.__module__}")
        if self._check is not None:
            self._check(cls)
        self[name] = cls
        return cls

    def choose(self, name: Any, field: str | None = None) -> T:
        """The class registered as ``name``; ConfigError naming ``field`` (default: ``what``) and the
        registered names otherwise."""
        check_choice(field or self.what, name, self)
        return self[name]


def _where(cls: Any) -> tuple[str, str]:
    return cls.__module__, cls.__qualname__
