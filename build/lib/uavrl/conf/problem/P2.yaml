# @package _global_
# P2: minimise energy on oval paths (eq. 15, reward 20b). Any curve works: add curve=...
defaults:
  - /problem/min_power_schema@problem
  - override /curve: oval
  - _self_

problem:
  name: P2
  kind: min_power
  reward_scale: 0.01
