# python -m uavrl.reproduce [reproduce=quick] [hydra/launcher=joblib] [only_assemble=true]  (make reproduce)
defaults:
  - reproduce_schema
  - reproduce: default
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

only_assemble: false   # true: assemble REPORT.md / report.html / report.json from reproduce.dir, run nothing
