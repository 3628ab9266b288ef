# python -m uavrl.paper_check [coverage.grid_n=101] [coverage.dt=0.1] [energy_dts=[1.0,4.0]]
defaults:
  - paper_check_schema
  - scenario: paper
  - energy: default      # unused by the audit itself (it tries every method), kept for the shared checks
  - flight: default
  - coverage: default    # the resolution of the T_max readings
  - limits: default
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

energy_dts: [0.1, 1.0, 4.0, 10.0]   # s: power sample steps to try
windows: [horizon, steady]              # coverage windows to try
device: cpu
resume: null

hydra:
  run:
    dir: runs/paper_check/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/paper_check-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  output_subdir: null
  job:
    chdir: false
