# The Crazyflie experiment (Section V-C) with the one change that makes its reported dynamics
# appear: rho < 0. Same drones and wake as testbed5 (Table II), line abreast 0.5 m apart.
#   rho = -10: each drone must *gain* upwash at 10 m^2/s^2 rather than merely not lose it. The
#     speed change that buys it is |rho| / |dE/dx|, largest where the wake gradient is
#     smallest: at the edges, which therefore fall back first, as in the paper's experiment.
#     With rho = 0 (the paper's stated value) the constraint is homogeneous in the gradient and
#     the edges lead instead (testbed5.yaml).
#   neighbour_speed = measured: the paper's constant-speed assumption, each neighbour at the
#     speed it was last seen flying.
#   horizon_s = 0.5: the turn-rate term is linearised over 0.5 s, so drones can slide sideways
#     into the seats (|y| ~ 2 b) instead of keeping the 2.5 b line spacing.
# Outcome: a V led by the centre drone in 9 of 12 seeds (this seed's at 16 s); speeds chatter
# between nominal and relaxed mode (relaxed ~27 % of steps), so this is not a hardware setting.
name: testbed5_rho
duration_s: 30.0
dt: 0.01
seed: 7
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
controller:
  epsilon: 0.2
  theta_g: 0.0
  rho: -10.0
  solver: clarabel
  neighbour_speed: measured
  horizon_s: 0.5
line_abreast:
  count: 5
  spacing_m: 0.5
  jitter_x_m: 0.02
