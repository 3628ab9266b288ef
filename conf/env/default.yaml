# The MDP (paper Sec. IV.A) and the training resolution every solver searches at (uavrl/envs/env_settings.py).
defaults:
  - env_schema
  - _self_

batch_size: 16     # designs stepped at once
n_steps: 20        # steps per episode (truncation by TorchRL's StepCounter)
step: 0.1          # one action unit moves a parameter by this fraction of half its box
start: random      # random | fixed (the design in curve.*)
grid_n: 41         # training resolution; the final report uses coverage.*
dt: 1.0            # s
num_workers: 1     # > 1: a TorchRL ParallelEnv of that many processes (batch_size split between them)
