# How the ground truth is searched (uavrl/solvers/refined_grid.py).
defaults:
  - scan_schema
  - _self_

n: 41             # coarse grid points per parameter, at the training resolution (env.grid_n, env.dt)
refine: zoom      # zoom (nested grids) | local (SciPy Powell, bounded) | none
refine_top: 4     # separate coarse optima refined
zoom_n: 9         # zoom: grid points per parameter of each zoomed grid
zoom_levels: 3    # zoom: nested grids per refined point
local_evals: 200  # local: evaluations per refined point
validate: 32      # best distinct designs re-evaluated at the report resolution (coverage.*)
polish_top: 2     # best validated designs polished by zoomed grids at the report resolution (0: none)
polish_levels: 3  # nested zoomed grids of each polish
batch: 256        # designs per physics call
