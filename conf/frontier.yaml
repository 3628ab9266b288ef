# python -m uavrl.frontier curve=spiral|oval [pareto.method=dense|nsga2] [pareto.n=61]
defaults:
  - frontier_schema
  - scenario: paper
  - curve: spiral
  - energy: default
  - flight: default
  - coverage: default   # the resolution of the front
  - pareto: default
  - limits: default
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

seed: 0
device: cpu
resume: null

hydra:
  run:
    dir: runs/frontier/${now:%Y-%m-%d_%H-%M-%S}_${curve.name}_${pareto.method}
  sweep:
    dir: runs/frontier-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${curve.name}_${pareto.method}
  output_subdir: null
  job:
    chdir: false
