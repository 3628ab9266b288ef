# @package _global_
# P1: minimise energy on spiral paths (eq. 12, reward 20a). Any curve works: add curve=...
defaults:
  - override /curve: spiral
problem:
  name: P1
  reward_scale: 0.01
