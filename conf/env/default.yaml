batch_size: 16     # designs stepped at once
n_steps: 20        # steps per episode (truncation)
step: 0.1          # one action unit moves a parameter by this fraction of half its box
start: random      # random | fixed (the design in curve.*)
grid_n: 41         # training resolution; the final report uses coverage.*
dt: 1.0            # s
