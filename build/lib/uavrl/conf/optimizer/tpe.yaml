# Optuna's TPE sampler (ask/tell from our code, in batches).
defaults:
  - tpe_schema
  - _self_

name: tpe
batch: 16    # trials asked before the batch is evaluated and told
startup: 16  # random trials before TPE models the objective
