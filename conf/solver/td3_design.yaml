# @package _global_
# TD3 whose episodes start at the case's design (env.start=fixed) with steps of 1 % of half the box:
# the agent's counterpart of cmaes_design.
defaults:
  - override /agent: td3

solver:
  name: td3_design
  kind: agent
env:
  start: fixed
  step: 0.01
