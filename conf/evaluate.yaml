# python -m uavrl.evaluate [curve=spiral|oval] [curve.k=...] [designs=FILE.csv] [case=P4_oval | problem=P4] [any override]
defaults:
  - evaluate_schema
  - scenario: paper
  - curve: spiral
  - energy: default
  - flight: default
  - coverage: default
  - limits: default
  - _self_
  - problem: null       # problem=<name> (conf/problem/), or the case's: its verdict is reported too
  - case: null          # case=<name>: an experiment preset of overrides (conf/case/), applied last
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

designs: null     # CSV with a header of the curve's parameters (k,zeta | a,b): one JSON line per row, in order
device: cpu       # cpu | cuda
max_plots: 8      # PNG figures for at most this many designs (all maps go to maps/)
batch: 16         # designs per batched pass (lowered to what limits.memory_gib allows)
resume: null      # a run folder to continue (after an interrupt), or auto
problem: null     # set by problem=<name> or the case's problem: its verdict is reported beside the numbers
case: null        # set by case=<name> (conf/case/): the case's name, label and ground truth

hydra:
  run:
    dir: runs/evaluate/${now:%Y-%m-%d_%H-%M-%S}_${curve.name}
  sweep:
    dir: runs/evaluate-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${curve.name}
  output_subdir: null
  job:
    chdir: false
