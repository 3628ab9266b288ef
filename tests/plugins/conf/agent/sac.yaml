# A test plugin agent (tests/plugins/sac_agent.py): soft actor-critic on TorchRL's SACLoss.
# Load with UAVRL_PLUGINS=sac_agent and hydra.searchpath=[file:///<abs path>/tests/plugins/conf].
defaults:
  - sac_schema
  - _self_

name: sac
hidden: [256, 256]
lr_actor: 3.0e-4
lr_critic: 3.0e-4
batch_size: 256
buffer_size: 1000000
tau: 0.005              # soft update of the target critics
gamma: 0.99
alpha_init: 1.0         # initial entropy temperature
lr_alpha: 3.0e-4        # learning rate of log(alpha)
target_entropy: null    # null: -(action dimensions), TorchRL's "auto"
