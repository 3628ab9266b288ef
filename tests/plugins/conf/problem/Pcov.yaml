# @package _global_
# A test plugin problem (tests/plugins/mean_outage.py): minimise the mean coverage outage
# 100 (1 - mean P_c) in %, ties to the lower power. Runs on any curve (curve=...).
# Load with UAVRL_PLUGINS=mean_outage and hydra.searchpath=[file:///<abs path>/tests/plugins/conf].
defaults:
  - /problem/min_mean_outage_schema@problem
  - _self_

problem:
  name: Pcov
  kind: min_mean_outage
  reward_scale: 1.0   # reward = -reward_scale x objective (per %)
  power_cap: null     # W: designs above it are infeasible (null: no cap)
  lambda_p: 1.0       # % of reward penalty per W above power_cap
