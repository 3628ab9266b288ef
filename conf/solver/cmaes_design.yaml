# @package _global_
# CMA-ES started at the case's design (curve.*) with a step of 1 % of the box: a local search, the
# recipe that finds flyable free-form designs (docs/results.md); separable above 30 parameters.
defaults:
  - override /optimizer: cmaes

solver:
  name: cmaes_design
  kind: optimizer
optimizer:
  start: design
  sigma0: 0.01
