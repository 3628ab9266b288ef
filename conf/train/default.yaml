# Default budget: finishes within 15 minutes on 2 CPU cores for every problem (uavrl/solvers/training_parts.py).
defaults:
  - train_schema
  - _self_

name: default
total_frames: 20032       # environment steps x designs: a multiple of frames_per_batch (313 x 64)
budget: 0                 # > 0: objective evaluations in all (steps, resets, greedy episodes); lowers total_frames
frames_per_batch: 64      # collected between gradient phases
init_random_frames: 1024  # uniform random actions first
updates_per_batch: 16     # 0: no learning (the comparison's TD3-without-learning ablation)
checkpoint_every: 20      # collector iterations
eval_every: 20            # iterations between greedy-policy episodes (eval/* metrics)
validate: 4               # best distinct designs re-evaluated at the report resolution
torch_threads: 1         # the networks are small: one thread is fastest (the coverage kernel has its own)
