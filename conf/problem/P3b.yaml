# @package _global_
# P3b: minimise the worst T_max on oval paths (eq. 18, reward 21b). Any curve works: add curve=...
defaults:
  - override /curve: oval
problem:
  name: P3b
  reward_scale: 0.1
