# @package _global_
# P3b on its paper curve (oval).
defaults:
  - override /problem: P3b
  - override /curve: oval

case:
  name: P3b
  label: P3b (oval)
