# Spiral family, eq. (1)-(2) (uavrl/physics/curves/spiral.py). Default design: Table 2's P1 optimum
# (k = 0.77, zeta = 4.2705 pi).
defaults:
  - spiral_schema
  - _self_

name: spiral
k: 0.77          # > 0: radial exponent of Q_s(s) = rho s^k e(zeta s)
zeta: 13.4163    # >= 0, radians: total turn of one leg
tau: 1000.0      # > 0, s: one outbound leg (Table 1); the period of the motion is 4 tau (wrap period4)
wrap: period4    # period4 | period2 | sawtooth: what a UAV does after reaching the edge
search: [k, zeta] # the parameters every solver searches (the rest stay at their values above); [k, zeta, tau]: P1 as eq. (12)
per_uav: []      # [T, theta]: each UAV's start offset T1..TN (s) and rotation theta1..thetaN (rad) become
                 # design parameters (curve.search=[T] searches all N); []: the paper's schedule
T: []            # with per_uav [T]: the N start offsets in s ([]: the family's schedule at the default design)
theta: []        # with per_uav [theta]: the N rotations in rad ([]: the family's)
box:             # search box of every solver: [low, high] per parameter
  k: [0.3, 1.2]
  zeta: [0.0, 70.0]
  tau: [100.0, 4000.0]
  T: []          # every T_i ([]: [0, one period of the default design])
  theta: []      # every theta_i ([]: [0, 2 pi])
