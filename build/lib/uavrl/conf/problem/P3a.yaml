# @package _global_
# P3a: minimise the worst T_max on spiral paths (eq. 17, reward 21a). Any curve works: add curve=...
defaults:
  - /problem/min_outage_schema@problem
  - override /curve: spiral
  - _self_

problem:
  name: P3a
  kind: min_outage
  reward_scale: 0.1
  tie_break: true   # equal worst T_max (to one coverage.dt): the lower average power wins
