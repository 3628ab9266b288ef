# SciPy's differential_evolution, vectorised (a population is one batched evaluation).
defaults:
  - de_schema
  - _self_

name: de
batch: 16           # (DE's population is popsize x D; unused)
popsize: 15         # SciPy's default
mutation: 0.5
recombination: 0.7
