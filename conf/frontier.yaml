# python -m uavrl.frontier curve=spiral|oval [pareto.method=dense|nsga2] [pareto.n=61] [case=P4_oval | problem=P4]
defaults:
  - frontier_schema
  - scenario: paper
  - curve: spiral
  - energy: default
  - flight: default
  - coverage: default   # the resolution of the front
  - pareto: default
  - limits: default
  - _self_
  - problem: null       # problem=<name> (conf/problem/), or the case's: its verdict is reported too
  - case: null          # case=<name>: an experiment preset of overrides (conf/case/), applied last
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

seed: 0
device: cpu
resume: null
problem: null     # set by problem=<name> or the case's problem: its verdict is reported beside the numbers
case: null        # set by case=<name> (conf/case/): the case's name, label and ground truth

hydra:
  run:
    dir: runs/frontier/${now:%Y-%m-%d_%H-%M-%S}_${curve.name}_${pareto.method}
  sweep:
    dir: runs/frontier-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${curve.name}_${pareto.method}
  output_subdir: null
  job:
    chdir: false
