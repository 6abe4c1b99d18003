# Disturbances (issue 16, the paper's future work): testbed5's five drones (config/testbed5.yaml,
# a V at 2.5-4.0 s), flown 20 s. The study (crates/paper/src/studies/disturbances.rs) runs this
# file over seeds 1-12 as it stands (the undisturbed flock), then with one agent removed at
# t = 8 s (the front agent, the one just behind it, the rearmost: a `leave` event), with one
# agent joining at 8 s 2 mu behind and 2 b outside the rearmost (an `agents` entry), and with
# `perception` noise (position_noise_m 0.001, 0.005, 0.02) or delay (delay_s 0.01, 0.05, 0.1).
# Run it alone with `anseroids sim config/studies/disturbances.yaml`.
name: disturbances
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
  accel_max: 3.0
controller:
  # The controller these studies were measured with before the one controller (issue 23):
  # testbed5's former settings, none of seat seeking, heading hold or separation rows.
  epsilon: 0.2
  theta_g: 0.0
  rho: -10.0
  solver: clarabel
  neighbour_speed: measured
  horizon_s: 1.0
  seat_target: 0.9
  seat_seeking: null
  heading_hold_s: null
  separation: null
line_abreast:
  count: 5
  spacing_m: 0.5
  jitter_x_m: 0.02
