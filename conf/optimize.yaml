# python -m uavrl.optimize optimizer=cmaes problem=P1 [case=P1] [budget=2000] [seed=0] [any override of uavrl.train's tree]
defaults:
  - optimize_schema
  - scenario: paper
  - curve: spiral
  - energy: default
  - flight: default
  - coverage: default   # the report resolution: the best designs are validated there
  - env: default        # env.grid_n, env.dt: the training resolution every solver searches at
  - problem: P1
  - optimizer: cmaes
  - limits: default
  - _self_
  - case: null          # case=<name>: an experiment preset of overrides (conf/case/), applied last
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

budget: 2000      # objective evaluations, exactly
validate: 4       # best distinct designs re-evaluated at the report resolution
seed: 0
device: cpu
figures: true          # the run's PNG figures (the numbers are written either way)
resume: null
case: null        # set by case=<name> (conf/case/): the case's name, label and ground truth

hydra:
  run:
    dir: runs/optimize/${now:%Y-%m-%d_%H-%M-%S}_${problem.name}_${curve.name}_${optimizer.name}_s${seed}
  sweep:
    dir: runs/optimize-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${problem.name}_${curve.name}_${optimizer.name}_s${seed}
  output_subdir: null
  job:
    chdir: false
