# @package _global_
defaults:
  - override /optimizer: cmaes

solver:
  name: cmaes
  kind: optimizer
