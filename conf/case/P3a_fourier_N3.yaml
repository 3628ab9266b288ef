# @package _global_
# P3a (least worst T_max) on the free-form family for three UAVs, tau searched: D = 43. Three disks of
# the coverage radius cannot cover the cell, so T_max = 0 is certified impossible. The ground truth
# is the best validated design of every solver and seed.
defaults:
  - /case/case_schema@case
  - override /problem: P3a
  - override /curve: fourier

scenario:
  N: 3
curve:
  search: [center, coef, tau]

case:
  name: P3a_fourier_N3
  label: P3a (free-form, N = 3, tau searched, D = 43)
  truth: best_known
