# @package _global_
# P4 on spirals with a cap the box can meet (the least worst T_max reachable is ~34 s at the training resolution).
defaults:
  - /case/case_schema@case
  - override /problem: P4
  - override /curve: spiral

case:
  name: P4_spiral_feasible
  label: P4 (spiral), T_th = 60 s
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
problem:
  t_th: 60.0
