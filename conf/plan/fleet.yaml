# @package _global_
# How many UAVs, decided by physics (docs/planning.md): N = 1..30, eleven SNR thresholds, own channels,
# caps 0, 10 and 30 s. Every cell has its certified formation (the shipped cover of its N, uavrl/data/covers.json);
# the dense fronts of the spiral and the oval, too costly for large fleets, are computed for N <= 8 only, the
# rings (two concentric rings at their own speeds) for every N >= 2, at the quick preset's resolutions. Units: dB, m, s.
defaults:
  - /plan/plan_schema@plan

plan:
  name: fleet
  dir: runs/plan-fleet
  uavs: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30]
  requirement: snr
  requirements: [0.1, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
  channels: [0]                  # formations need own channels
  rho: [4000.0]
  H: [100.0]
  caps: [0.0, 10.0, 30.0]
  families: []
  search_tau: true
  families_up_to: 8              # above: formations and the rings
  assignments: roundrobin
env:
  grid_n: 21
  dt: 2.0
coverage:
  grid_n: 41
  dt: 0.5
pareto:
  n: 7
