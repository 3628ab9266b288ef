# @package _global_
defaults:
  - override /agent: ddpg

solver:
  name: ddpg
  kind: agent
