# @package _global_
# CMA-ES with BIPOP restarts (Hansen 2009): large-population runs (doubling, as IPOP) alternate with
# short runs of small populations and small steps, each regime given the same evaluations.
defaults:
  - override /optimizer: cmaes

solver:
  name: cmaes_bipop
  kind: optimizer
optimizer:
  restarts: bipop
