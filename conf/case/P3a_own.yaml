# @package _global_
# P3a on the spiral with each UAV its own k, zeta, start offset and rotation (D = 20 searched;
# curve.per_uav, docs/problems.md). No grid is affordable: the ground truth is the best validated
# design of every solver and seed (case.truth=best_known).
defaults:
  - /case/case_schema@case
  - override /problem: P3a
  - override /curve: spiral

curve:
  per_uav: [k, zeta, T, theta]
  search: [k, zeta, T, theta]

case:
  name: P3a_own
  label: P3a (spiral, each UAV its own k, zeta, T, theta, D = 20)
  truth: best_known
