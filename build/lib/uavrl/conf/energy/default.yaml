# default = the curve's physically meaningful method: spiral cycle, oval exact.
# Others: spiral leg (the paper's apparent convention), oval eq16.
defaults:
  - energy_schema
  - _self_

method: default
dt: 1.0          # s between power samples (at most the sampled span: a spiral leg, an oval lap / quarter)
