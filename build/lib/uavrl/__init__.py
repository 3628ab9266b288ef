"""uavrl: UAV path planning for coverage-hole avoidance at least propulsion energy."""

__version__ = "0.1.0"
