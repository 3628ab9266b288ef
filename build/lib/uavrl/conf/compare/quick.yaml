# @package _global_
# A comparison that finishes within 5 minutes on 2 cores (run by a test): three cases, two seeds,
# coarse resolutions.
defaults:
  - /compare/compare_schema@compare

compare:
  name: quick
  budget: 256
  seeds: 2
  cases: [P1, P3b, P4_spiral_infeasible]
  solvers: [td3, ddpg, td3_nolearn, cmaes, de, sobol, random, tpe]
  dir: runs/compare-quick
  within: 0.01
budget: ${compare.budget}
train:
  budget: ${compare.budget}
  total_frames: 100000000
  frames_per_batch: 32
  init_random_frames: 64
  updates_per_batch: 4
  checkpoint_every: 4
  eval_every: 4
env:
  grid_n: 21
  dt: 2.0
  n_steps: 5
coverage:
  grid_n: 41
  dt: 0.5
scan:
  n: 11
  zoom_n: 5
  zoom_levels: 2
agent:
  batch_size: 32
