# @package _global_
# The default comparison: every solver, every case, 5 seeds, 1000 evaluations each (docs/compare.md).
defaults:
  - /compare/compare_schema@compare

compare:
  name: default
  budget: 1000
  seeds: 5
  cases: [P1, P2, P3a, P3b, P4_spiral_feasible, P4_spiral_infeasible, P4_oval]
  solvers: [td3, ddpg, td3_nolearn, cmaes, de, sobol, random, tpe]
  dir: runs/compare
  within: 0.01
budget: ${compare.budget}      # the optimisers' budget
train:                         # the agents' budget and rhythm (every evaluation counts)
  budget: ${compare.budget}
  total_frames: 100000000      # capped by the budget
  frames_per_batch: 64
  init_random_frames: 256
  updates_per_batch: 16
  checkpoint_every: 8
  eval_every: 8
