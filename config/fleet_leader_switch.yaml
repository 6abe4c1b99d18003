# Leader switching through the node graph: config/fleet_testbed5.yaml's five Crazyflies with
# the peel-off rule of config/studies/leader_switch.yaml (docs/model.md, "Parameters"), its
# time at the front cut to 50 s so that a 100 s flight sees the front handed over once and
# the V re-formed (a yield takes ~35 s: out, back along the flock, in to a seat). The
# peel-off needs room: the flock spreads over ~4.5 m across its heading (1.7 m without), so
# the net here is 8 m x 8 m; in testbed5's 4 m net the geofence would hold the leaver.
fleet:
  name: testbed5_leader_switch
  backend: mock
  rate_hz: 100
  pose_timeout_s: 0.5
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
  # Pinned to testbed5's former controller (before the one controller of issue 23) with the
  # peel-off rule: with the one controller's defaults this file's 100 s flight ended in an
  # echelon whose front was the same drone at 30 s and at 98 s (tests/launch_e2e.rs); leader
  # switching under the one controller is measured offline first (config/studies/).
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
  leader_switch:
    after_s: 50.0
    yield_speed: 0.8
    lead_below: 0.1
    max_yield_s: 60.0
    hold_floor: 0.3
    peel_off: {heading: 0.8, out_speed: 1.5, side_m: 0.8, behind_m: 0.8, in_heading: 0.2, join_m: 0.4}
lab:
  flight_height_m: 0.5
  takeoff_s: 2.0
  separation_m: 0.3   # the bridge keeps drones this far apart (centre to centre; 0 = off)
  # A common Crazyflie net, 4 m x 4 m x 2 m: the bridge's geofence (drones are held at its
  # edge, and land if they get more than margin_m outside).
  arena:
    min: [-4.0, -4.0, 0.0]
    max: [4.0, 4.0, 2.0]
  # The model plane slides along theta_g at the flock's own speed (the treadmill): the flock
  # flies its formation for as long as it likes and stays near the arena's centre. `fixed`
  # flies it straight through the lab instead (it then needs a 15 m long hall for 30 s).
  frame: moving
  # Full-state setpoints (cmd_full_state): every firmware controller tracks them, so do
  # crazyswarm2 before 1.0.4 and its sim backend; `velocity_world` needs PID and >= 1.0.4.
  setpoint: full_state
mock:
  tau_s: 0.2
  pose_rate_hz: 100
  noise_m: 0.0
  latency_s: 0.0
  drop_rate: 0.0
  seed: 1
# crazyswarm2's crazyflies.yaml (fileversion 3, as crazyswarm2 1.0.5 reads it; a lab can point
# `crazyflies:` at its own file instead, see config/crazyflies_lab.yaml)
fileversion: 3
robots:
  cf1: {enabled: true, uri: "radio://0/80/2M/E7E7E7E701", initial_position: [0.0, -1.0, 0.0], type: cf21}
  cf2: {enabled: true, uri: "radio://0/80/2M/E7E7E7E702", initial_position: [0.01, -0.5, 0.0], type: cf21}
  cf3: {enabled: true, uri: "radio://0/80/2M/E7E7E7E703", initial_position: [-0.01, 0.0, 0.0], type: cf21}
  cf4: {enabled: true, uri: "radio://0/90/2M/E7E7E7E704", initial_position: [0.015, 0.5, 0.0], type: cf21}
  cf5: {enabled: true, uri: "radio://0/90/2M/E7E7E7E705", initial_position: [-0.005, 1.0, 0.0], type: cf21}
robot_types:
  cf21:
    motion_capture: {tracking: librigidbodytracker, marker: default_single_marker, dynamics: default}
    big_quad: false
    battery: {voltage_warning: 3.8, voltage_critical: 3.7}
all:
  # /<id>/pose is the on-board estimate, logged; the bridge flies by it (fastest log period 10 ms)
  firmware_logging:
    enabled: true
    default_topics:
      pose: {frequency: 100}  # Hz
      status: {frequency: 2}  # Hz, battery voltage for the bridge's low-battery rule
  firmware_params:
    commander: {enHighLevel: 1}
    stabilizer:
      estimator: 2   # 1: complementary, 2: kalman
      controller: 1  # 1: PID tracks every setpoint type; 2 Mellinger and 5 Lee full_state only
    locSrv: {extPosStdDev: 1.0e-3, extQuatStdDev: 0.05}
  reference_frame: world
  broadcasts: {num_repeats: 15, delay_between_repeats_ms: 1}
