# @package _global_
# P2 on its paper curve (oval).
defaults:
  - /case/case_schema@case
  - override /problem: P2
  - override /curve: oval

case:
  name: P2
  label: P2 (oval)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
