# Oval family, eq. (3)-(5) (uavrl/physics/curves/oval.py). Default design: Table 3's "Oval 2"
# (a = 2510 m, b = 4000 m).
defaults:
  - oval_schema
  - _self_

name: oval
a: 2510.0            # m, 0 <= a <= b
b: 4000.0            # m, 0 < b <= scenario.rho
tau: 1000.0          # > 0, s: one lap, the period of the motion (Table 1)
schedule: delay      # delay | rotate | both: how the N copies are placed
traverse: continuous # continuous | jump: quarters 2 and 4 reversed, or eq. (5) literally
search: [a, b]       # the parameters every solver searches (the rest stay at their values above); [a, b, tau]: P2 as eq. (15)
per_uav: []          # [T, theta]: each UAV's start offset T1..TN (s) and rotation theta1..thetaN (rad) become
                     # design parameters (curve.search=[T] searches all N); []: the paper's schedule
T: []                # with per_uav [T]: the N start offsets in s ([]: the family's schedule at the default design)
theta: []            # with per_uav [theta]: the N rotations in rad ([]: the family's)
box:                 # search box of every solver: [low, high] per parameter (a <= b is kept)
  a: [0.0, 4000.0]
  b: [50.0, 4000.0]   # b > 0: a UAV at rest would need infinite power
  tau: [100.0, 4000.0]
  T: []          # every T_i ([]: [0, one period of the default design])
  theta: []      # every theta_i ([]: [0, 2 pi])
