# python -m uavrl.amortize [train] [context=default] [curve=oval|formation] [agent=td3|ddpg] [train=amortize_quick]
#   [blind=true] [resume=RUN_DIR]; then: python -m uavrl.amortize query policy=RUN_DIR N=7 gamma_db=2 ...
#   and python -m uavrl.amortize judge policy=RUN_DIR [blind_policy=RUN_DIR]
defaults:
  - amortize_schema
  - scenario: paper     # gamma0 and the airframe; each context sets N, gamma, rho and H
  - problem: P4         # the context sets problem.t_th
  - curve: oval
  - energy: default
  - flight: default
  - coverage: default   # the report resolution (query and judge validate there)
  - env: default        # env.batch_size contexts a step, env.grid_n and env.dt the training resolution
  - agent: td3
  - logger: csv
  - train: amortize
  - context: default
  - limits: default
  - _self_
  - override curve: oval  # (problem P4 picks the spiral, for uavrl.train)
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

curve:
  search: [a, b, tau]   # the oval with its period searched (D = 3); lengths scale with each context's rho
agent:
  gamma: 0.0            # one step per episode: the critic's target is the reward itself
blind: false            # true: the context-blind ablation (the policy sees zeros)
validation: 32          # fixed validation contexts the greedy policy answers every train.eval_every batches
reward: log             # log: -ln(P4's reward objective / the level-flight floor), the same order | problem: P4's eq. 22-23
seed: 0
device: cpu
figures: true
resume: null
case: null              # (no case: every context poses its own P4)

hydra:
  run:
    dir: runs/amortize/${now:%Y-%m-%d_%H-%M-%S}_${context.name}_${curve.name}_${agent.name}_s${seed}
  sweep:
    dir: runs/amortize-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${context.name}_${curve.name}_${agent.name}_s${seed}
  output_subdir: null
  job:
    chdir: false
