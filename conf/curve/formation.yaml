# Formation family (uavrl/physics/curves/formation.py): every UAV circles the cell's centre, radius r,
# `turns` laps per tau (sign: direction), UAV i at the angle 2 pi i/N at t = 0. Default: one ring of N
# equally spaced UAVs near the level-flight optimum speed (2 pi 2400 / 500 = 30.2 m/s).
# per_uav [r, theta] (search [r, theta, tau], D = 2N + 1): a rigidly rotating formation;
# per_uav [r, turns, theta]: concentric rings at their own speeds.
defaults:
  - formation_schema
  - _self_

name: formation
r: 2400.0            # m, 0 < r <= scenario.rho: the circle's radius
turns: 1.0           # laps per tau, 0 < |turns| <= 16 (sign: direction, + anticlockwise)
tau: 500.0           # > 0, s: the period
search: [r, tau]     # the parameters every solver searches (the rest stay at their values above)
per_uav: []          # [r, theta]: a rigid rotation; [r, turns, theta]: rings at own speeds; [T, theta] too
T: []                # with per_uav [T]: the N start offsets in s ([]: 0)
theta: []            # with per_uav [theta]: the N angles at t = 0 in rad ([]: 2 pi i/N)
box:                 # search box of every solver: [low, high] per parameter
  r: [50.0, 4000.0]
  turns: [-4.0, 4.0]
  tau: [100.0, 4000.0]
  T: []
  theta: []
