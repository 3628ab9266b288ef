# @package _global_
defaults:
  - override /optimizer: tpe

solver:
  name: tpe
  kind: optimizer
