# Leader switching (issue 16, the paper's future work): testbed5's five drones and controller
# (config/testbed5.yaml) flown for 10 minutes with the decentralised leader-switch rule below.
# The study (crates/paper/src/studies/leader_switch.rs) flies it over seeds 1-3 as it stands
# and without `controller.leader_switch`, and compares the spread of the agents' energy.
# Run it alone with `anseroids sim config/studies/leader_switch.yaml`.
name: leader_switch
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
  accel_max: 3.0
controller:
  epsilon: 0.2
  theta_g: 0.0
  rho: -10.0
  solver: clarabel
  neighbour_speed: measured
  horizon_s: 1.0
  seat_target: 0.9
  # Leader switching (crates/model/src/controller/leader_switch.rs): after 30 s at E ~ 0
  # (E above -0.1 W_seat) an agent flies at 0.8 v* until E <= -0.5 W_seat (a seat) or 20 s.
  leader_switch:
    after_s: 30.0
    yield_speed: 0.8
    lead_below: 0.1
    seated_above: 0.5
    max_yield_s: 20.0
line_abreast:
  count: 5
  spacing_m: 0.5
  jitter_x_m: 0.02
