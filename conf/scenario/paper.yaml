# Table 1 of the paper. Units: s, m, kg, m/s^2; SNRs in dB. Ranges: uavrl/physics/scenario.py.
defaults:
  - scenario_schema
  - _self_

N: 5             # number of UAVs
rho: 4000.0      # m: cell radius
H: 100.0         # m: UAV altitude
gamma0_db: 70.0  # dB: reference received SNR at 1 m
gamma_db: 0.1    # dB: received-SNR threshold
c1: 0.00092      # kg/m: parasitic-drag coefficient, eq. (7)
c2: 2250.0       # kg m^3/s^4: induced-drag coefficient, eq. (7)
m: 10.0          # kg: UAV mass
g: 9.81          # m/s^2: gravity (not in Table 1; 9.81 gives the ring's 104.15 W)
channels: null   # the channel of each UAV (labels 0 .. N-1); null: each its own (the paper); [0,0,0,0,0]: full reuse
threshold: snr   # snr: SINR >= gamma | rate: gamma_K = 2^(r K) - 1 over K channels in use (K = N: gamma)
assignment: static  # static: channels as listed | proximity: the K channels given out anew each sample (closest co-channel UAVs farthest apart)
