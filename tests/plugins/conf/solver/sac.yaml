# @package _global_
# A test plugin solver for uavrl.compare: the SAC agent of tests/plugins/sac_agent.py.
# Load with UAVRL_PLUGINS=sac_agent and hydra.searchpath=[file:///<abs path>/tests/plugins/conf].
defaults:
  - override /agent: sac

solver:
  name: sac
  kind: agent
