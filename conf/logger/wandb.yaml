# Weights & Biases; offline unless WANDB_MODE says otherwise (no network needed)
name: wandb
project: uavrl
mode: offline
