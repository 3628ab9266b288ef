# Amortised training for tests and demos: under a minute.
defaults:
  - train_schema
  - _self_

name: amortize_quick
total_frames: 1024
budget: 0
frames_per_batch: 64
init_random_frames: 256
updates_per_batch: 8
checkpoint_every: 4
eval_every: 4
validate: 1
torch_threads: 1
