# The report resolution of the P_c / T_max maps (uavrl/physics/coverage.py).
defaults:
  - coverage_schema
  - _self_

grid_n: 101          # grid points per side of linspace(-rho, rho, n)^2, kept inside the disk (>= 3)
dt: 0.1              # s between coverage samples (<= the window)
window: horizon      # horizon: t in [0, horizon), runs not wrapped | steady: one whole period of each design, runs wrapped
horizon: 1000.0      # s: the span every design is judged over in the horizon window (Table 1's tau)
hole_threshold: 0.9  # a point with P_c below this is a coverage hole
backend: auto        # auto: the C kernel on the CPU when it builds, else torch | native | torch (same maps)
threads: 0           # threads of the C kernel; 0: what is left to this process (UAVRL_THREADS, OMP_NUM_THREADS)
