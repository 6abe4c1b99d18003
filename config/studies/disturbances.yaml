# Disturbances (issue 16, the paper's future work): testbed5's five drones under the one controller
# (config/testbed5.yaml; no `controller` section: the defaults), flown 20 s. The study (crates/paper/src/studies/disturbances.rs) runs this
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
line_abreast:
  count: 5
  spacing_m: 0.5
  jitter_x_m: 0.02
