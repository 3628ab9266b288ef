# @package _global_
# The default plan (docs/planning.md): N = 1..30, four SNR thresholds, own channels and full reuse,
# five caps, every family with tau searched; the spiral's and the oval's dense fronts for N <= 8 (above
# them the rings and, on own channels, the certified formations answer). Units: dB (or bit/s/Hz with
# requirement: rate), m, s.
defaults:
  - /plan/plan_schema@plan

plan:
  name: default
  dir: runs/plan
  uavs: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30]
  requirement: snr               # snr: requirements in dB | rate: in bit/s/Hz of the whole band
  requirements: [0.1, 3.0, 6.0, 10.0]
  channels: [0, 1]               # 0: every UAV its own channel | K: UAV i on channel i mod K (1: full reuse)
  rho: [4000.0]                  # m
  H: [100.0]                     # m
  caps: [0.0, 10.0, 30.0, 100.0, 300.0]  # s: caps on the worst T_max over the cell
  families: []                   # []: every registered family with a fixed set of own parameters (not fourier)
  search_tau: true               # search tau with each family's own parameters (eqs. 12, 15)
  families_up_to: 8              # null: the families' fronts for every N | M: only for N <= M (above: formations and the rings)
  assignments: roundrobin        # roundrobin: UAV i on channel i mod K | all: every partition into K channels (N <= 7) | proximity: given out anew each sample
pareto:
  n: 11                          # a dense 11^3 front per (family, cell)
