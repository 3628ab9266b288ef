# python -m uavrl.plan [plan=quick] [hydra/launcher=joblib]
# The fleet planner: see uavrl/plan/__main__.py and docs/planning.md. This file is also one cell's job.
defaults:
  - plan_schema
  - scenario: paper     # gamma0 and the airframe; N, rho, H, the threshold and the channels come from cell.*
  - curve: spiral       # set per family by the planner
  - energy: default
  - flight: default
  - coverage: default   # the report resolution: every front design is validated there
  - env: default        # env.grid_n, env.dt: the resolution the fronts are searched at
  - pareto: default     # the front of each (family, cell): dense, pareto.n per searched parameter
  - limits: default
  - plan: default       # the grid of cells, the caps, the families (a preset)
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

seed: 0
device: cpu
resume: auto          # a cell whose folder holds its finished run is skipped, an unfinished one computed again
flight:
  enforce: false      # true: designs outside the fixed-wing limits are no answers (about 0.1 s per design searched)
cell:                 # one cell of the grid (set by the planner's sweeps)
  N: 5
  mode: snr
  requirement: 0.1
  channels: 0
  rho: 4000.0
  H: 100.0
  assignment: ""      # "": UAV i on channel i mod K | a partition, e.g. 00111 (plan.assignments=all)
hydra:
  run:
    dir: ${plan.dir}/single/${curve.name}/N${cell.N}_K${cell.channels}_${cell.mode}${cell.requirement}_rho${cell.rho}_H${cell.H}
  sweep:
    dir: ${plan.dir}/cells/${curve.name}
    subdir: N${cell.N}_K${cell.channels}_${cell.mode}${cell.requirement}_rho${cell.rho}_H${cell.H}
  output_subdir: null
  job:
    chdir: false
