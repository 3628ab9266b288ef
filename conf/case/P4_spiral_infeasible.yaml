# @package _global_
# P4 on spirals with the paper's cap, 1 s, which no spiral of the box meets (docs/physics.md).
defaults:
  - /case/case_schema@case
  - override /problem: P4
  - override /curve: spiral

case:
  name: P4_spiral_infeasible
  label: P4 (spiral), T_th = 1 s (the paper's; infeasible)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
problem:
  t_th: 1.0
