# Default budget: finishes within 15 minutes on 2 CPU cores for every problem.
name: default
total_frames: 20000       # objective evaluations (designs x steps) in all
frames_per_batch: 64      # collected between gradient phases
init_random_frames: 1024  # uniform random actions first
updates_per_batch: 16
checkpoint_every: 20      # collector iterations
eval_every: 20          # iterations between greedy-policy episodes (eval/* metrics)
