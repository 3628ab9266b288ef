# @package _global_
# P3a on its paper curve (spiral).
defaults:
  - /case/case_schema@case
  - override /problem: P3a
  - override /curve: spiral

case:
  name: P3a
  label: P3a (spiral)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
