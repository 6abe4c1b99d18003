# The paper's Crazyswarm simulation (Section V-C, Table II): 11 agents line abreast, 60 s.
# Gamma, Omega and L are the Raven's scaled by 100, as in the paper; kappa = 0. Flown by the
# one controller (no `controller:` section: the defaults of
# crates/model/src/controller/params.rs, the same as testbed5's; docs/model.md).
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
  accel_max: 3.0
line_abreast:
  count: 11
  spacing_m: 0.5
  jitter_x_m: 0.005
