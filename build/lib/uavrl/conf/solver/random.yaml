# @package _global_
defaults:
  - override /optimizer: random

solver:
  name: random
  kind: optimizer
