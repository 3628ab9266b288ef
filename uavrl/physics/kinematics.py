"""The motion types below every other physics module: a UAV's Cartesian state on its path.

The trajectory families (:mod:`uavrl.physics.curves`) produce it and the propulsion power
(:mod:`uavrl.physics.energy`) reads it; it imports no other uavrl module.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from torch import Tensor


@dataclass
class Kinematics:
    """Cartesian state on the path: ``pos`` in m, ``vel`` in m/s, ``acc`` in m/s^2, last dim (x, y)."""

    pos: Tensor
    vel: Tensor | None = None
    acc: Tensor | None = None
