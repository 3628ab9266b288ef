# The scenarios one amortised policy answers (uavrl/amortize/context.py): uniform in each range.
defaults:
  - context_schema
  - _self_

name: default
N: [3, 10]             # UAVs (integers, uniform)
gamma_db: [0.1, 6.0]   # dB: SNR threshold
rho: [2000.0, 6000.0]  # m: cell radius
H: [50.0, 300.0]       # m: altitude
t_th: [0.0, 300.0]     # s: cap on every point's T_max (problem P4)
zero_cap_share: 0.25   # share of contexts with a cap of exactly 0 s (a hole-free cell)
channels: own          # every UAV its own channel (K = N)
