# @package _global_
# P2: minimise energy on oval paths (eq. 15, reward 20b). Any curve works: add curve=...
defaults:
  - override /curve: oval
problem:
  name: P2
  reward_scale: 0.01
