"""Physics of the UAV coverage problem: batched torch (plus a C kernel for the coverage maps on the
CPU, :mod:`uavrl.physics.native`), no RL.

Trajectory families (eq. 1-5, :mod:`uavrl.physics.curves`), propulsion power (eq. 6-8, 13, 16),
coverage and outage maps (eq. 9-10).
"""

from uavrl.physics.coverage import (
    CoverageResult,
    CoverageSpec,
    coverage,
    outage_maps,
    user_grid,
)
from uavrl.physics.curves import (
    CURVES,
    Curve,
    Oval,
    Param,
    Spiral,
    make_curve,
    register_curve,
)
from uavrl.physics.energy import (
    oval_power_eq16,
    power_eq8,
    spiral_power_eq13,
)
from uavrl.physics.evaluator import EnergySpec, Evaluation, evaluate_designs
from uavrl.physics.flight import FlightSpec, flight_envelope
from uavrl.physics.scenario import Scenario

__all__ = [
    "CURVES",
    "CoverageResult",
    "CoverageSpec",
    "Curve",
    "EnergySpec",
    "Evaluation",
    "FlightSpec",
    "Oval",
    "Param",
    "Scenario",
    "Spiral",
    "coverage",
    "evaluate_designs",
    "flight_envelope",
    "make_curve",
    "outage_maps",
    "oval_power_eq16",
    "power_eq8",
    "register_curve",
    "spiral_power_eq13",
    "user_grid",
]
