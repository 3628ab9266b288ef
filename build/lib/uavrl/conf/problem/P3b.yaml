# @package _global_
# P3b: minimise the worst T_max on oval paths (eq. 18, reward 21b). Any curve works: add curve=...
defaults:
  - /problem/min_outage_schema@problem
  - override /curve: oval
  - _self_

problem:
  name: P3b
  kind: min_outage
  reward_scale: 0.1
  tie_break: true   # equal worst T_max (to one coverage.dt): the lower average power wins
