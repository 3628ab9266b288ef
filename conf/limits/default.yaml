# What a run may plan to use; a request over a limit is refused before anything runs (uavrl/shell/resources.py).
defaults:
  - limits_schema
  - _self_

memory_gib: 0.0   # GiB; 0: half of this machine's RAM
disk_gib: 0.0     # GiB of outputs; 0: 90 % of the free disk
hours: 48.0       # h: longest a run may plan to compute (a lower bound: refusals are certain)
