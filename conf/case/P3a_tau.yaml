# @package _global_
# P3a (least worst T_max, spiral) with tau searched: min over k, zeta, tau (D = 3).
defaults:
  - /case/case_schema@case
  - override /problem: P3a
  - override /curve: spiral

curve:
  search: [k, zeta, tau]

case:
  name: P3a_tau
  label: P3a (spiral, tau searched)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
