# Leader switching on eleven agents (issue 16): config/flock11.yaml's agents and controller
# flown for 10 minutes with the peel-off rule of config/studies/leader_switch.yaml, retuned
# for eleven: the followers' floor at 0.9 v*0 (0.3 on five), the drop back at 0.6 v*0 (0.8)
# and the step out at 1.2 v*0 (1.5). With the five-drone settings the eleven-agent V ended
# fragmented in 12 of 12 seeds (docs/model.md, "Parameters"). The study
# (crates/paper/src/studies/leader_switch.rs) flies it over seeds 1-12 with the rule and
# seeds 1-3 without it.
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
  seat_seeking: null
  heading_hold_s: null
  separation: null
  leader_switch:
    after_s: 120.0
    yield_speed: 0.6
    lead_below: 0.1
    max_yield_s: 120.0
    hold_floor: 0.9
    peel_off: {heading: 0.8, out_speed: 1.2, side_m: 0.8, behind_m: 0.8, in_heading: 0.2, join_m: 0.4}
line_abreast:
  count: 11
  spacing_m: 0.5
  jitter_x_m: 0.005
