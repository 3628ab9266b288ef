"""Trajectory families (eq. 1-5): one module each, registered by name.

``spiral`` (k, zeta), ``oval`` (a, b), the free-form ``fourier`` (each UAV its own closed
Fourier path) and ``formation`` (UAVs circling the centre: rings, rigid rotations) are built in; a new family is one module with a
:class:`Curve` subclass decorated with :func:`register_curve`, plus one YAML (docs/extending.md).
"""

from uavrl.physics.curves.base import Curve, Extra, Kinematics, Param, Polar
from uavrl.physics.curves.formation import Formation
from uavrl.physics.curves.fourier import Fourier
from uavrl.physics.curves.oval import Oval
from uavrl.physics.curves.registry import CURVES, make_curve, register_curve
from uavrl.physics.curves.spiral import Spiral

__all__ = [
    "CURVES",
    "Curve",
    "Extra",
    "Formation",
    "Fourier",
    "Kinematics",
    "Oval",
    "Param",
    "Polar",
    "Spiral",
    "make_curve",
    "register_curve",
]
