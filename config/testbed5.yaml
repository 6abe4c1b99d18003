# The paper's Crazyflie experiment (Section V-C): 5 drones in a line 0.5 m apart, flown by the
# one controller (no `controller:` section: every setting is the default of
# crates/model/src/controller/params.rs, the same for every fleet; docs/model.md). The V forms
# behind the centre drone in about 3 s (`anseroids robustness`, docs/robustness.md).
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
  accel_max: 3.0
line_abreast:
  count: 5
  spacing_m: 0.5
  jitter_x_m: 0.02
