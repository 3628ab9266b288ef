# @package _global_
# The ground truth (uavrl.scan's solver): its own budget (scan.*), not compare.budget.
solver:
  name: scan
  kind: scan
