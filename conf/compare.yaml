# python -m uavrl.compare [compare=quick] [hydra/launcher=joblib] [only_assemble=true]
# Every solver on every case under one budget; see uavrl/compare.py and docs/compare.md.
defaults:
  - compare_schema
  - scenario: paper
  - curve: spiral
  - energy: default
  - flight: default
  - coverage: default   # the report resolution: every solver's best designs are validated there
  - env: default        # the training resolution every solver searches at, and the MDP
  - problem: P1
  - agent: td3
  - logger: none
  - train: default
  - optimizer: cmaes
  - scan: default
  - limits: default
  - compare: default    # what is compared, the budget, the seeds, the folder (a preset)
  - case: P1            # set by the comparison's sweep: the problem (and curve, T_th) of a job
  - solver: td3         # set by the comparison's sweep: agent, optimiser or ground truth
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

seed: 0
device: cpu
figures: false          # the run's PNG figures (the numbers are written either way)
resume: auto          # a job whose folder holds its finished run is skipped, an unfinished one resumed
validate: 4
only_assemble: false
compile:
  enabled: false
  mode: default
  warmup: 1

hydra:
  run:
    dir: ${compare.dir}/single/${case.name}/${solver.name}/s${seed}
  sweep:
    dir: ${compare.dir}/jobs
    subdir: ${case.name}/${solver.name}/s${seed}
  output_subdir: null
  job:
    chdir: false
