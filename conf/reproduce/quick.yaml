# A reproduction that finishes within 5 minutes on 2 cores (run by a test): coarse resolutions,
# small budgets; the numbers are NOT the report's, only its structure is.
defaults:
  - reproduce_schema
  - _self_

name: quick
dir: runs/reproduce-quick
problems: [P1, P2, P3a, P3b, P4]
curves: [spiral, oval]   # families of the paper, front and trade-off phases (any registered family with parameters of its own)
t_th:                    # s: P4 caps of the trade-off sweep per family (TD3 runs; phase sweep_<family>)
  spiral: [60.0]
  oval: [5.0]
physics: [coverage.grid_n=21, coverage.dt=2.0]
search: [env.grid_n=11, env.dt=10.0, env.n_steps=5]
train: [train=quick, train.total_frames=128, train.init_random_frames=64, agent.batch_size=32]
scan: [scan.n=7, scan.zoom_n=3, scan.zoom_levels=1, scan.validate=4, scan.refine_top=2]
pareto: [pareto.n=9, pareto.evaluations=96, pareto.pop_size=16]
phases: []           # phases to run (empty: all): audit, paper, truth, td3, front, sweep_<family>, tau_<family>
free_form: true      # phase front_free: the free-form family's NSGA-II front in Fig. 12
tau_budget: 32       # evaluations of each CMA-ES run of the tau phases
