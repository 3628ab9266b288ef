# @package _global_
# A plan that finishes within 5 minutes on 2 cores (run by a slow test): five fleets, two thresholds,
# own channels and full reuse, three caps, coarse resolutions.
defaults:
  - /plan/plan_schema@plan

plan:
  name: quick
  dir: runs/plan-quick
  uavs: [2, 3, 4, 5, 6]
  requirement: snr
  requirements: [0.1, 6.0]
  channels: [0, 1]
  rho: [4000.0]
  H: [100.0]
  caps: [0.0, 30.0, 100.0]
  families: []
  search_tau: true
  families_up_to: null           # null: the families' fronts for every N | M: only for N <= M (above: formations and the rings)
  assignments: roundrobin
env:
  grid_n: 21
  dt: 2.0
coverage:
  grid_n: 41
  dt: 0.5
pareto:
  n: 7
