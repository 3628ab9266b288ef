# Free-form family (uavrl/physics/curves/fourier.py): each UAV flies its own closed path, a Fourier
# series of curve.harmonics terms in x and y with the common period tau. D = N (4K + 2) + 1 (71 for
# N = 5, K = 3). Default design: every UAV on the ring of radius curve.ring, UAV i delayed by
# i tau/N (the oval family's a = b = ring, schedule=delay). The fixed-wing limits (flight.*) bind by
# default for this family.
defaults:
  - fourier_schema
  - _self_

name: fourier
harmonics: 3         # K >= 1 (<= 16): Fourier terms per coordinate
ring: 2600.0         # m, 0 <= ring <= scenario.rho: the default design's ring
tau: 1000.0          # > 0, s: the common period of every UAV's path
search: null         # null: every centre and term (D - 1 parameters); groups: [center, coef, tau]
per_uav: []          # refused: each UAV's offset and rotation are in its coefficients
center: []           # 2N values cx1, cy1, cx2, ... in m ([]: the default design, every centre 0)
coef: []             # 4KN values per UAV i, harmonic k: ax{k}_i, bx{k}_i, ay{k}_i, by{k}_i in m ([]: the ring)
box:                 # search box of every solver; a path a solver moves is kept over the cell
  center: []         # every centre coordinate ([]: [-rho/2, rho/2])
  coef: []           # every term ([]: [-rho, rho])
  tau: [100.0, 4000.0]
