# @package _global_
# The ablation: TD3's collector, random starts and exploration noise, no gradient step.
defaults:
  - override /agent: td3

solver:
  name: td3_nolearn
  kind: agent
train:
  updates_per_batch: 0
