# For tests and demos: under a minute.
name: quick
total_frames: 512
frames_per_batch: 64
init_random_frames: 128
updates_per_batch: 4
checkpoint_every: 2
eval_every: 2
