"""The registry of trajectory families: ``conf/curve/<name>.yaml`` selects ``CURVES[name]``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

from uavrl.core.errors import ConfigError
from uavrl.physics.curves.base import Curve
from uavrl.physics.scenario import Scenario
from uavrl.core.registry import Registry


def _declares_parameters(cls: type[Curve]) -> None:
    if not cls.params:
        raise ConfigError(f"curve {cls.name!r} declares no parameters")


CURVES: Registry[type[Curve]] = Registry("curve", check=_declares_parameters)
"""Family name -> class. Built-in: ``spiral``, ``oval``; plugins add theirs (docs/extending.md)."""

C = TypeVar("C", bound=type[Curve])


def register_curve(cls: C) -> C:
    """Class decorator: make a :class:`Curve` subclass selectable as ``curve=<cls.name>``."""
    return CURVES.register(cls)


def make_curve(name: str, scenario: Scenario, per_uav: Sequence[str] = (), **options: str) -> Curve:
    """Build a curve by registry name with its convention options (``wrap``, ``schedule``, ...)
    and the schedule groups ``per_uav`` that become per-UAV design parameters (``curve.per_uav``)."""
    cls = CURVES.choose(name)
    return cls(scenario, per_uav=per_uav, **options) if per_uav else cls(scenario, **options)
