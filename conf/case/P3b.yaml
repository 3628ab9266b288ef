# @package _global_
# P3b on its paper curve (oval).
defaults:
  - /case/case_schema@case
  - override /problem: P3b
  - override /curve: oval

case:
  name: P3b
  label: P3b (oval)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
