# DDPG: one critic, actor and targets updated every step (uavrl/agents/ddpg.py).
defaults:
  - ddpg_schema
  - _self_

name: ddpg
hidden: [256, 256]
lr_actor: 3.0e-4
lr_critic: 3.0e-4
batch_size: 256
buffer_size: 1000000
sigma: 0.1
sigma_end: 0.1
sigma_anneal_frames: 1
tau: 0.005
gamma: 0.99
