# @package _global_
# P4 on ovals (beyond the paper, which leaves it out): T_th = 5 s.
defaults:
  - /case/case_schema@case
  - override /problem: P4
  - override /curve: oval

case:
  name: P4_oval
  label: P4 (oval), T_th = 5 s
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
problem:
  t_th: 5.0
