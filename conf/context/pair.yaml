# Two scenarios only (a test of whether a policy tells contexts apart): the zero-cap share picks between
# a hole-free cell (T_th = 0 s) and a loose cap (T_th = 300 s); everything else is Table 1's.
defaults:
  - context_schema
  - _self_

name: pair
N: [5, 5]
gamma_db: [0.1, 0.1]
rho: [4000.0, 4000.0]
H: [100.0, 100.0]
t_th: [300.0, 300.0]
zero_cap_share: 0.5
channels: own
