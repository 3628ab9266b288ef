# @package _global_
# P3a on the spiral with each UAV's start offset and rotation searched beside k, zeta (D = 12;
# curve.per_uav, docs/problems.md). No grid is affordable at this dimension: the ground truth is
# the best validated design of every solver and seed (case.truth=best_known).
defaults:
  - /case/case_schema@case
  - override /problem: P3a
  - override /curve: spiral

curve:
  per_uav: [T, theta]
  search: [k, zeta, T, theta]

case:
  name: P3a_schedule
  label: P3a (spiral, per-UAV schedules, D = 12)
  truth: best_known
