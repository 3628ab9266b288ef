# default = the curve's physically meaningful method: spiral cycle, oval exact.
# Others: spiral leg (the paper's apparent convention), oval eq16.
method: default
dt: 1.0          # s between power samples
