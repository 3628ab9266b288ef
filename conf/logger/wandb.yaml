# @package logger.wandb
# Weights & Biases (pip install 'uavrl[wandb]'); offline unless WANDB_MODE says otherwise (no network
# needed). Beside the csv logger: logger=[csv,wandb]
defaults:
  - wandb_schema
  - _self_

project: uavrl
mode: offline
group: null     # null: <case> or <problem>_<curve>, then _<solver>: the experiment
tags: []        # beside the case, problem, family, solver and seed
csv: true       # also write the CSV metrics (metrics/scalars/*.csv); once when logger=[csv,wandb]
