# python -m uavrl.evaluate [curve=spiral|oval] [curve.k=...] [designs=FILE.csv] [any override]
defaults:
  - scenario: paper
  - curve: spiral
  - energy: default
  - coverage: default
  - _self_

designs: null     # CSV with columns k,zeta (spiral) or a,b (oval): one JSON line per row, in order
device: cpu       # cpu | cuda
max_plots: 8      # PNG figures for at most this many designs (all maps go to maps.npz)

hydra:
  run:
    dir: runs/evaluate/${now:%Y-%m-%d_%H-%M-%S}_${curve.name}
  sweep:
    dir: runs/evaluate-multirun/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
