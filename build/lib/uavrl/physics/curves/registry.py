"""The registry of trajectory families: ``conf/curve/<name>.yaml`` selects ``CURVES[name]``."""

from __future__ import annotations

from typing import TypeVar

from uavrl.errors import ConfigError, check_choice
from uavrl.physics.curves.base import Curve
from uavrl.physics.scenario import Scenario

CURVES: dict[str, type[Curve]] = {}
"""Family name -> class. Built-in: ``spiral``, ``oval``; plugins add theirs (docs/extending.md)."""

C = TypeVar("C", bound=type[Curve])


def register_curve(cls: C) -> C:
    """Class decorator: make a :class:`Curve` subclass selectable as ``curve=<cls.name>``."""
    old = CURVES.get(cls.name)
    if old is not None and old is not cls and (old.__module__, old.__qualname__) != (cls.__module__, cls.__qualname__):
        raise ConfigError(f"curve {cls.name!r} is registered twice: {old.__module__} and {cls.__module__}")
    if not cls.params:
        raise ConfigError(f"curve {cls.name!r} declares no parameters")
    CURVES[cls.name] = cls
    return cls


def make_curve(name: str, scenario: Scenario, **options: str) -> Curve:
    """Build a curve by registry name with its convention options (``wrap``, ``schedule``, ...)."""
    check_choice("curve", name, CURVES)
    return CURVES[name](scenario, **options)
