# @package _global_
# P3a: minimise the worst T_max on spiral paths (eq. 17, reward 21a). Any curve works: add curve=...
defaults:
  - override /curve: spiral
problem:
  name: P3a
  reward_scale: 0.1
