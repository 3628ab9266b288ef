# A test plugin family (tests/plugins/wobble.py): r = radius (1 - depth (1 - cos 3 phi) / 2),
# psi = phi + surge sin phi, phi = 2 pi t / tau. Load with UAVRL_PLUGINS=wobble and
# hydra.searchpath=[file:///<abs path>/tests/plugins/conf].
defaults:
  - wobble_schema
  - _self_

name: wobble
radius: 3000.0   # m, 0 < radius <= scenario.rho: outer radius of the lobes
depth: 0.3       # 0 <= depth < 1: the radius dips to radius (1 - depth) three times a lap
surge: 0.3       # 0 <= surge < 1: angular speed omega (1 + surge cos phi)
spin: ccw        # ccw | cw
box:             # search box of every solver: [low, high] per parameter
  radius: [500.0, 4000.0]
  depth: [0.0, 0.9]
  surge: [0.0, 0.9]
