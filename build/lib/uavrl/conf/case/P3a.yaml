# @package _global_
# P3a on its paper curve (spiral).
defaults:
  - override /problem: P3a
  - override /curve: spiral

case:
  name: P3a
  label: P3a (spiral)
