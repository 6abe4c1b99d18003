# Leader switching on eleven agents (issue 16): config/flock11.yaml's agents and controller
# flown for 10 minutes with config/studies/leader_switch.yaml's peel-off rule. The study
# (crates/paper/src/studies/leader_switch.rs) flies it over seeds 1-3 with and without the
# rule: the rule, tuned on five agents, does not keep this V (README, "Leader switching").
name: leader_switch_flock11
duration_s: 600.0
dt: 0.01
seed: 1
record_every_s: 0.1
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
  leader_switch:
    after_s: 120.0
    yield_speed: 0.8
    lead_below: 0.1
    max_yield_s: 120.0
    hold_floor: 0.3
    peel_off: {heading: 0.8, out_speed: 1.5, side_m: 0.8, behind_m: 0.8, in_heading: 0.2, join_m: 0.4}
line_abreast:
  count: 11
  spacing_m: 0.5
  jitter_x_m: 0.005
