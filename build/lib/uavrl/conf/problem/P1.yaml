# @package _global_
# P1: minimise energy on spiral paths (eq. 12, reward 20a). Any curve works: add curve=...
defaults:
  - /problem/min_power_schema@problem
  - override /curve: spiral
  - _self_

problem:
  name: P1
  kind: min_power
  reward_scale: 0.01
