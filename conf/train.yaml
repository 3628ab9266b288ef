# python -m uavrl.train problem=P4 curve=spiral [agent=ddpg] [train=quick] [logger=wandb] [resume=RUN_DIR]
defaults:
  - scenario: paper
  - curve: spiral
  - energy: default
  - coverage: default   # the report resolution of result.json
  - env: default        # the training resolution and the MDP
  - problem: P4
  - agent: td3
  - logger: csv
  - train: default
  - _self_

seed: 0
device: cpu
resume: null      # a run folder to continue to the same total budget

hydra:
  run:
    dir: runs/train/${now:%Y-%m-%d_%H-%M-%S}_${problem.name}_${curve.name}_${agent.name}_s${seed}
  sweep:
    dir: runs/train-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${problem.name}_${curve.name}_${agent.name}_s${seed}
  job:
    chdir: false
