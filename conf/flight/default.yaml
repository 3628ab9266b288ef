# Fixed-wing limits every design is reported against (uavrl/physics/flight.py, docs/physics.md).
# Defaults: Zeng & Zhang 2017's numerical examples (v in [3, 100] m/s, acceleration <= 5 m/s^2).
defaults:
  - flight_schema
  - _self_

v_min: 3.0         # m/s: least airspeed
v_max: 100.0       # m/s: top airspeed
load_max: 1.1224   # largest load factor sqrt(1 + (a_n/g)^2) of a level turn (a_n <= 5 m/s^2)
dt: 0.1            # s between the samples of one period at which the limits are read
enforce: null      # true: a design outside the limits is infeasible in every problem; null: the family's default
                   # (off for the paper's spiral and oval, which impose no limits; on for curve=fourier)
