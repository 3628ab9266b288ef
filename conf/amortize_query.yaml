# python -m uavrl.amortize query policy=RUN_DIR N=7 gamma_db=2 rho=3000 H=120 t_th=0 [refine=100] [extrapolate=true]
defaults:
  - amortize_query_schema
  - limits: default
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

policy: null        # a run folder of python -m uavrl.amortize (or its policy.pt)
N: 5                # UAVs
gamma_db: 0.1       # dB: SNR threshold
rho: 4000.0         # m: cell radius
H: 100.0            # m: altitude
t_th: 0.0           # s: cap on every point's T_max (0: no coverage hole anywhere, ever)
refine: 0           # CMA-ES evaluations warm-started at the policy's design (0: zero-shot only)
extrapolate: false  # true: answer a scenario outside the trained distribution (with a warning)
refine_sigma: 0.03  # the refinement's initial CMA-ES step, a fraction of the box
seed: 0
device: cpu
resume: null

hydra:
  run:
    dir: runs/amortize_query/${now:%Y-%m-%d_%H-%M-%S}_N${N}_${gamma_db}dB
  sweep:
    dir: runs/amortize_query-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_N${N}_${gamma_db}dB
  output_subdir: null
  job:
    chdir: false
