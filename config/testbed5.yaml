# The paper's Crazyflie experiment (Section V-C): 5 drones in a line 0.5 m apart.
# Same parameters and controller as flock11 (Table II; rho, horizon, accel_max and seat_target
# explained there). The edges fall back first and a V forms: 12 of seeds 1-12, every follower
# saving 12-17 % of its drag. Seed 7's apex is a3, one off centre.
name: testbed5
duration_s: 20.0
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
  accel_max: 1.5
controller:
  epsilon: 0.2
  theta_g: 0.0
  rho: -4.0
  solver: clarabel
  neighbour_speed: measured
  horizon_s: 0.5
  seat_target: 0.85
line_abreast:
  count: 5
  spacing_m: 0.5
  jitter_x_m: 0.02
