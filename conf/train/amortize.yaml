# Amortised training (python -m uavrl.amortize): one evaluation per frame (one step per context).
defaults:
  - train_schema
  - _self_

name: amortize
total_frames: 60032       # contexts answered while training (938 x 64)
budget: 0                 # (not used: frames are evaluations)
frames_per_batch: 64
init_random_frames: 2048
updates_per_batch: 16
checkpoint_every: 50
eval_every: 25
validate: 1               # (not used)
torch_threads: 1
