# CMA-ES from the `cma` library (uavrl/optimizers/library.py), on the box normalised to [0, 1]^D.
defaults:
  - cmaes_schema
  - _self_

name: cmaes
batch: 16          # (CMA-ES picks its own population; unused)
sigma0: 0.3        # initial step size, as a fraction of the box
popsize: 0         # 0: cma's default 4 + 3 ln D
max_popsize: 4096  # restarts double the population up to this
start: center      # center: the first run starts at the box's centre | design: at the design in curve.*
separable: auto    # auto: diagonal (separable) CMA-ES above 30 searched parameters | on | off
restarts: ipop     # ipop: each restart doubles the population | bipop: alternates that with small runs
