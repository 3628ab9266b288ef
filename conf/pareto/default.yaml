# How the Pareto fronts of (worst T_max, average power) are computed (uavrl/solvers/front.py).
defaults:
  - pareto_schema
  - _self_

method: dense      # dense (a grid over the box) | nsga2 (pymoo) | rings (curve=formation curve.per_uav=[r,turns,theta]: two rings)
n: 61              # dense: grid points per parameter
pop_size: 40       # nsga2: population
evaluations: 2000  # nsga2: evaluations at the report resolution
batch: 64          # designs per physics call
start: box         # nsga2's first population: box (spread over it) | design (around the design in curve.*)
spread: 0.01       # nsga2 with start=design: the first population's step, a fraction of the box
