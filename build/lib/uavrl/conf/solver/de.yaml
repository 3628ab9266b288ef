# @package _global_
defaults:
  - override /optimizer: de

solver:
  name: de
  kind: optimizer
