# @package _global_
defaults:
  - override /optimizer: sobol

solver:
  name: sobol
  kind: optimizer
