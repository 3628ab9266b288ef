# python -m uavrl.train problem=P4 curve=spiral [case=P4_oval] [agent=ddpg] [train=quick] [logger=[csv,wandb]] [resume=RUN_DIR]
defaults:
  - train_schema
  - scenario: paper
  - curve: spiral
  - energy: default
  - flight: default
  - coverage: default   # the report resolution of result.json
  - env: default        # the training resolution and the MDP
  - problem: P4
  - agent: td3
  - logger: csv
  - train: default
  - limits: default
  - _self_
  - case: null          # case=<name>: an experiment preset of overrides (conf/case/), applied last
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

seed: 0
device: cpu
figures: true          # the run's PNG figures (the numbers are written either way)
resume: null
case: null        # set by case=<name> (conf/case/): the case's name, label and ground truth      # a run folder to continue, or auto (continue the run in this run's own folder if any)
compile:          # torch.compile of the update step
  enabled: false
  mode: default
  warmup: 1       # updates run eagerly before the compiled step takes over

hydra:
  run:
    dir: runs/train/${now:%Y-%m-%d_%H-%M-%S}_${problem.name}_${curve.name}_${agent.name}_s${seed}
  sweep:
    dir: runs/train-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${problem.name}_${curve.name}_${agent.name}_s${seed}
  output_subdir: null
  job:
    chdir: false
