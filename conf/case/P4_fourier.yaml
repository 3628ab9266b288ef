# @package _global_
# P4 (least power, every point's T_max <= problem.t_th) on the free-form family with tau searched:
# D = 71 for N = 5 (docs/physics.md). The fixed-wing limits bind (the family's default). No grid is
# affordable: the ground truth is the best validated design of every solver and seed.
defaults:
  - /case/case_schema@case
  - override /problem: P4
  - override /curve: fourier

curve:
  search: [center, coef, tau]

case:
  name: P4_fourier
  label: P4 (free-form, N = 5, tau searched, D = 71)
  truth: best_known
