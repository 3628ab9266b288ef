# The full reproduction (within 60 minutes on 2 cores): report resolution grid 101, dt 0.1 s.
defaults:
  - reproduce_schema
  - _self_

name: default
dir: runs/reproduce
problems: [P1, P2, P3a, P3b, P4]
curves: [spiral, oval]   # families of the paper, front and trade-off phases (any registered family with parameters of its own)
t_th:                    # s: P4 caps of the trade-off sweep per family (TD3 runs; phase sweep_<family>)
  spiral: [40.0, 60.0, 100.0, 200.0]
  oval: [2.0, 5.0, 20.0]
physics: []            # overrides for every job (scenario.*, coverage.*, curve conventions, ...)
search: []             # overrides for the searching jobs (env.*)
train: []              # overrides for the TD3 jobs (train.*, agent.*)
scan: []               # overrides for the ground-truth jobs (scan.*)
pareto: [pareto.n=61, pareto.evaluations=2000]
phases: []           # phases to run (empty: all): audit, paper, truth, td3, front, sweep_<family>, tau_<family>
free_form: true      # phase front_free: the free-form family's NSGA-II front (tau searched, from its default ring) in Fig. 12
tau_budget: 1000     # evaluations of each CMA-ES run of the tau phases (each problem with tau searched)
