# @package _global_
# The free-form family at the budget its dimension needs (docs/compare.md): N = 5 P4 (D = 71) and
# N = 3 P3a (D = 43), 5000 evaluations per solver and seed, at the default resolutions (search at
# (41, 1 s), validation at (101, 0.1 s)). TPE is left out: its cost grows with the square of the
# trials (170 s per 2000 at D = 71, about 18 min per job at 5000).
defaults:
  - /compare/compare_schema@compare

compare:
  name: free
  budget: 5000
  seeds: 2
  cases: [P4_fourier, P3a_fourier_N3]
  solvers: [cmaes_design, cmaes, cmaes_bipop, de, sobol, random, td3, td3_design, td3_nolearn, ddpg]
  dir: runs/compare-free
  within: 0.01
budget: ${compare.budget}
train:
  budget: ${compare.budget}
  total_frames: 100000000
  frames_per_batch: 64
  init_random_frames: 256
  updates_per_batch: 16
  checkpoint_every: 8
  eval_every: 8
