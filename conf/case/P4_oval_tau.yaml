# @package _global_
# P4 (least power with every point's T_max <= 5 s, oval) with tau searched: min over a, b, tau (D = 3).
defaults:
  - /case/case_schema@case
  - override /problem: P4
  - override /curve: oval

curve:
  search: [a, b, tau]

case:
  name: P4_oval_tau
  label: P4 (oval, tau searched), T_th = 5 s
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
problem:
  t_th: 5.0
