# @package _global_
defaults:
  - override /agent: td3

solver:
  name: td3
  kind: agent
