# python -m uavrl.optimize optimizer=cmaes problem=P1 [budget=2000] [seed=0] [any override of uavrl.train's tree]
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
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

budget: 2000      # objective evaluations, exactly
validate: 4       # best distinct designs re-evaluated at the report resolution
seed: 0
device: cpu
figures: true          # the run's PNG figures (the numbers are written either way)
resume: null

hydra:
  run:
    dir: runs/optimize/${now:%Y-%m-%d_%H-%M-%S}_${problem.name}_${curve.name}_${optimizer.name}_s${seed}
  sweep:
    dir: runs/optimize-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${problem.name}_${curve.name}_${optimizer.name}_s${seed}
  output_subdir: null
  job:
    chdir: false
