# @package logger.csv
# CSV files under the run folder (default): metrics/scalars/<name>.csv. Several loggers at once:
# logger=[csv,wandb] (each option's settings sit under its own name: logger.wandb.project=...)
defaults:
  - csv_schema
  - _self_
