# The paper's Crazyswarm simulation (Section V-C, Table II): 11 agents line abreast, 60 s.
# Gamma, Omega and L are the Raven's scaled by 100, as in the paper; kappa = 0.
# The controller settings that make the V emerge (docs/emergence.md):
#   rho = -4 m^2/s^2: each drone must gain upwash, not merely keep it (the paper states rho = 0, with
#     which the constraint is blind to the wake's strength and the edge agents lead instead);
#   neighbour_speed = measured: the constant-speed assumption, at each neighbour's last speed;
#   horizon_s = 0.75: the turn-rate term over 0.75 s, so agents can slide into the seats (0.5
#     formed 12 V in 12 at 13-14 s, one at 42 s, but followers kept within +-25 % of the leader's
#     speed only 87-92 % of the time after; 0.75 forms the V at 7.5-12 s, 91.6-95.1 %);
#   accel_max = 1.5 m/s^2: a speed-change bound (without it seated agents flip between v_min
#     and v_max);
#   seat_target = 0.85: the demand to gain upwash fades out at 85 % of a seat's upwash and E may
#     rise beyond it, so a seated follower rests on the rear slope of its leader's wake at the
#     leader's speed instead of probing for more (without it the outermost followers lose energy).
# A V in 11 of seeds 1-12 (seed 3 ends fragmented), every follower saving energy. One side of
# the V still reshuffles once at 28-31 s (seed 2): a follower drifts sideways inside the heading
# band, loses its seat and the chain behind it slows (VSOON.md).
name: flock11
duration_s: 60.0
dt: 0.01
seed: 2
params:
  b: 0.2
  gamma: 124.0
  omega_core: 6768.0
  mu: 0.4
  sigma: 0.26
  kappa: 0.0
  c1: 160000.0
  c2: 5000.0
  lift: 1870.0
  upwash_gain: 0.01
  v_min: 0.01
  v_max: 2.0
  omega_max: 1.0
  accel_max: 1.5
controller:
  epsilon: 0.2
  theta_g: 0.0
  rho: -4.0
  solver: clarabel
  neighbour_speed: measured
  horizon_s: 0.75
  seat_target: 0.85
line_abreast:
  count: 11
  spacing_m: 0.5
  jitter_x_m: 0.005
