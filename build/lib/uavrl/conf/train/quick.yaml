# For tests and demos: under a minute.
defaults:
  - train_schema
  - _self_

name: quick
total_frames: 512
budget: 0
frames_per_batch: 64
init_random_frames: 128
updates_per_batch: 4
checkpoint_every: 2
eval_every: 2
validate: 2
torch_threads: 1         # the networks are small: one thread is fastest (the coverage kernel has its own)
