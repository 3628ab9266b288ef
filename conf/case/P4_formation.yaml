# @package _global_
# P4 with T_th = 0 s on the formation family: Table 1's cell and five UAVs, one regular ring rotating
# rigidly about the centre, searched over its radius r and period tau (D = 2), at a 2 dB requirement
# (R = 2509.9 m), where a ring of five covers the cell only for r in [2357.6, 2509.9] m. Its optimum
# is certified in closed form (docs/compare.md, tests/test_formation_case.py): r = R (the centre is the
# binding point), the speed of least circling power there: 99.9402 W at tau = 525.36 s.
defaults:
  - /case/case_schema@case
  - override /problem: P4
  - override /curve: formation

scenario:
  gamma_db: 2.0
problem:
  t_th: 0.0

case:
  name: P4_formation
  label: P4 (formation, one ring of 5 at 2 dB, r and tau searched), T_th = 0 s
  truth: certified   # the closed-form optimum, validated at the report resolution (docs/compare.md)
