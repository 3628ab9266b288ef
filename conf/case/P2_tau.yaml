# @package _global_
# P2 as eq. (15) states it: min over tau, a, b on the oval (tau searched in curve.box.tau).
defaults:
  - /case/case_schema@case
  - override /problem: P2
  - override /curve: oval

curve:
  search: [a, b, tau]

case:
  name: P2_tau
  label: P2 (oval, tau searched)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
