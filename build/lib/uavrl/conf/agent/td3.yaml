# TD3 (Table 1 of the paper): twin critics, delayed actor, target policy smoothing (uavrl/agents/td3.py).
defaults:
  - td3_schema
  - _self_

name: td3
hidden: [256, 256]
lr_actor: 3.0e-4
lr_critic: 3.0e-4
batch_size: 256
buffer_size: 1000000    # capacity; the buffer never holds more than train.total_frames
sigma: 0.1              # exploration noise std (normalised action units) ...
sigma_end: 0.1          # ... annealed to this ...
sigma_anneal_frames: 1  # ... over this many frames
tau: 0.005              # soft target update
gamma: 0.99
policy_noise: 0.2       # target policy smoothing noise
noise_clip: 0.5
policy_delay: 2         # critic updates per actor update
