# Weights & Biases; offline unless WANDB_MODE says otherwise (no network needed)
defaults:
  - wandb_schema
  - _self_

name: wandb
project: uavrl
mode: offline
