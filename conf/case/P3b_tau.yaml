# @package _global_
# P3b (least worst T_max, oval) with tau searched: min over a, b, tau (D = 3).
defaults:
  - /case/case_schema@case
  - override /problem: P3b
  - override /curve: oval

curve:
  search: [a, b, tau]

case:
  name: P3b_tau
  label: P3b (oval, tau searched)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
