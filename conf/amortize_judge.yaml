# python -m uavrl.amortize judge policy=RUN_DIR [blind_policy=RUN_DIR] [heldout=100] [budget=1000] [refine=100]
defaults:
  - amortize_judge_schema
  - limits: default
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

policy: null        # a run folder of python -m uavrl.amortize
blind_policy: null  # the context-blind ablation (python -m uavrl.amortize blind=true), or null
heldout: 100        # held-out contexts (drawn with seed + 2 000 003: none is a training context)
budget: 1000        # evaluations of the per-query CMA-ES from the box's centre
refine: 200         # evaluations of the CMA-ES warm-started at the policy's design (0: none)
keep: 2             # best distinct designs of each search validated at the report resolution
refine_sigma: 0.03  # the refinement's initial CMA-ES step, a fraction of the box
seed: 0
device: cpu
resume: null

hydra:
  run:
    dir: runs/amortize_judge/${now:%Y-%m-%d_%H-%M-%S}_h${heldout}_b${budget}
  sweep:
    dir: runs/amortize_judge-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_h${heldout}_b${budget}
  output_subdir: null
  job:
    chdir: false
