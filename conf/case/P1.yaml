# @package _global_
# P1 on its paper curve (spiral).
defaults:
  - /case/case_schema@case
  - override /problem: P1
  - override /curve: spiral

case:
  name: P1
  label: P1 (spiral)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
