# DDPG: one critic, actor updated every step.
name: ddpg
hidden: [256, 256]
lr_actor: 3.0e-4
lr_critic: 3.0e-4
batch_size: 256
buffer_size: 1000000
sigma: 0.1
tau: 0.005
gamma: 0.99
