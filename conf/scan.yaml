# python -m uavrl.scan problem=P3b curve=oval [case=P3b] [scan.n=61] [scan.refine=local] [any override of uavrl.train's tree]
defaults:
  - scan_schema
  - scenario: paper
  - curve: spiral
  - energy: default
  - flight: default
  - coverage: default   # the report resolution: where the optimum is chosen
  - env: default        # env.grid_n, env.dt: the training resolution of the coarse grid and the refinement
  - problem: P1
  - scan: default
  - limits: default
  - _self_
  - case: null          # case=<name>: an experiment preset of overrides (conf/case/), applied last
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

device: cpu
figures: true          # the run's PNG figures (the numbers are written either way)
resume: null
case: null        # set by case=<name> (conf/case/): the case's name, label and ground truth

hydra:
  run:
    dir: runs/scan/${now:%Y-%m-%d_%H-%M-%S}_${problem.name}_${curve.name}
  sweep:
    dir: runs/scan-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${problem.name}_${curve.name}
  output_subdir: null
  job:
    chdir: false
