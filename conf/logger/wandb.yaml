# Weights & Biases; offline unless WANDB_MODE says otherwise (no network needed)
defaults:
  - wandb_schema
  - _self_

name: wandb
project: uavrl
mode: offline
group: null     # null: <problem>_<curve>_<solver>, the experiment
tags: []        # beside the problem, family, solver and seed
csv: true       # also write the CSV metrics (metrics/scalars/*.csv)
