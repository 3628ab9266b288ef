# Uniform random search over the box.
defaults:
  - random_schema
  - _self_

name: random
batch: 16
