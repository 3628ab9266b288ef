# @package _global_
# P4: minimise energy s.t. T_max <= T_th at every grid point (eq. 19, reward 22-23). Any curve: add curve=...
defaults:
  - /problem/min_power_outage_cap_schema@problem
  - override /curve: spiral
  - _self_

problem:
  name: P4
  kind: min_power_outage_cap
  reward_scale: 0.01
  t_th: 1.0        # s: cap on every point's T_max
  lambda_c: 1.0    # W of penalty per grid point over the cap (eq. 23)
