"""The fleet planner (``python -m uavrl.plan``): the fewest UAVs and least power per scenario and
T_max cap. :mod:`uavrl.plan.settings` (``plan.*``, ``cell.*``), :mod:`uavrl.plan.cell` (one job),
:mod:`uavrl.plan.assemble` (the answers), :mod:`uavrl.plan.report` (PLAN.md and the heat maps)."""
