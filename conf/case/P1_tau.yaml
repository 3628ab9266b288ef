# @package _global_
# P1 as eq. (12) states it: min over tau, k, zeta on the spiral (tau searched in curve.box.tau).
defaults:
  - /case/case_schema@case
  - override /problem: P1
  - override /curve: spiral

curve:
  search: [k, zeta, tau]

case:
  name: P1_tau
  label: P1 (spiral, tau searched)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
