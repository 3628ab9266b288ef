# @package _global_
# A test plugin case for uavrl.compare: the plugin problem Pcov (in %) on the plugin family wobble.
# Load with UAVRL_PLUGINS=wobble,mean_outage and hydra.searchpath=[file:///<abs path>/tests/plugins/conf].
defaults:
  - /case/case_schema@case
  - override /problem: Pcov
  - override /curve: wobble

case:
  name: Pcov_wobble
  label: Pcov (wobble)
  truth: scan        # uavrl.scan's validated grid is the ground truth (best_known: the best of the runs)
curve:
  box:
    radius: [300.0, 900.0]   # rings of at most 900 m: every design has a mean outage > 0 (not flat)
