# Scrambled Sobol points (scipy.stats.qmc.Sobol) over the box.
defaults:
  - sobol_schema
  - _self_

name: sobol
batch: 16   # points per batched evaluation (a power of 2 keeps Sobol's balance)
