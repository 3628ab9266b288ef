# @package _global_
# P1 on its paper curve (spiral).
defaults:
  - override /problem: P1
  - override /curve: spiral

case:
  name: P1
  label: P1 (spiral)
