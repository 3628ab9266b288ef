# Spiral family, eq. (1)-(2) (uavrl/physics/curves/spiral.py). Default design: Table 2's P1 optimum
# (k = 0.77, zeta = 4.2705 pi).
defaults:
  - spiral_schema
  - _self_

name: spiral
k: 0.77          # > 0: radial exponent of Q_s(s) = rho s^k e(zeta s)
zeta: 13.4163    # >= 0, radians: total turn of one leg
wrap: period4    # period4 | period2 | sawtooth: what a UAV does after reaching the edge
box:             # search box of every solver: [low, high] per parameter
  k: [0.3, 1.2]
  zeta: [0.0, 70.0]
